"""The history-free part of the features: everything one frame of the scene determines."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from citf_core.features.centrality import scene_centralities
from citf_core.features.config import FeatureConfig
from citf_core.features.pairwise import pairwise_safety


@dataclass(frozen=True)
class FrameValues:
    """Per-vehicle values of one frame, each (N,): inputs to the windowed features.

    ttc_s, srp, drv: the instantaneous safety indices.
    n_neighbors: int64 |N_i|, the frame's term of the cumulative degree.
    closeness, eigenvector, betweenness, power, katz: the scene centralities.
    """

    ttc_s: np.ndarray
    srp: np.ndarray
    drv: np.ndarray
    n_neighbors: np.ndarray
    closeness: np.ndarray
    eigenvector: np.ndarray
    betweenness: np.ndarray
    power: np.ndarray
    katz: np.ndarray

    def centralities(self, cum_degree: np.ndarray) -> np.ndarray:
        """(N, 6) centralities in CENTRALITY_NAMES order, given the cumulative degree (N,)."""
        return np.stack(
            [cum_degree, self.closeness, self.eigenvector, self.betweenness, self.power, self.katz],
            axis=1,
        )


def frame_values(
    ids: Sequence[object] | np.ndarray,
    pos_m: np.ndarray,
    vel_mps: np.ndarray,
    acc_mps2: np.ndarray,
    frame: int,
    config: FeatureConfig,
) -> FrameValues:
    """Safety indices, neighbour counts and centralities of every vehicle of one frame.

    pos_m, vel_mps, acc_mps2: (N, 2) float, world frame. ids and frame only name vehicles
    in error messages (coincident vehicles raise ValueError).
    """
    safety = pairwise_safety(pos_m, vel_mps, acc_mps2, config, ids, frame)
    cent = scene_centralities(safety.adjacency, safety.distance_m)
    return FrameValues(
        ttc_s=safety.ttc_s,
        srp=safety.srp,
        drv=safety.drv,
        n_neighbors=safety.adjacency.sum(axis=1).astype(np.int64),
        closeness=cent.closeness,
        eigenvector=cent.eigenvector,
        betweenness=cent.betweenness,
        power=cent.power,
        katz=cent.katz,
    )


def check_kinematics(pos_m: np.ndarray, vel_mps: np.ndarray, acc_mps2: np.ndarray) -> None:
    """Raise ValueError unless the three arrays are finite and (N, 2) of one N."""
    for name, arr in (("pos_m", pos_m), ("vel_mps", vel_mps), ("acc_mps2", acc_mps2)):
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] != pos_m.shape[0]:
            raise ValueError(f"{name} must be (N, 2) with N = {pos_m.shape[0]}, got {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} contains NaN or infinite values")
