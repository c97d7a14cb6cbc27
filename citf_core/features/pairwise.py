"""Per-frame pairwise quantities and the safety indices that need no history.

Everything here works on one frame of N vehicles; arrays are (N, 2) in SI units,
world frame. See FEATURES.md, "Per pair, per frame".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from citf_core.features.config import FeatureConfig
from citf_core.features.kernels import pairwise_kernel


@dataclass(frozen=True)
class PairwiseSafety:
    """Per-vehicle instantaneous safety values and the interaction graph of one frame.

    ttc_s: (N,) min(ttc_max, min TTC over neighbours).
    srp: (N,) max R_ij over neighbours (0 without neighbours).
    drv: (N,) max Ṙ_ij over neighbours (0 without neighbours).
    adjacency: (N, N) bool, True where 0 < d_ij <= r (no self loops).
    distance_m: (N, N) float, d_ij.
    """

    ttc_s: np.ndarray
    srp: np.ndarray
    drv: np.ndarray
    adjacency: np.ndarray
    distance_m: np.ndarray


def pairwise_safety(
    pos_m: np.ndarray,
    vel_mps: np.ndarray,
    acc_mps2: np.ndarray,
    config: FeatureConfig,
    ids: Sequence[object] | np.ndarray,
    frame: int,
) -> PairwiseSafety:
    """TTC, SRP and DRV per vehicle, and the r-neighbourhood graph, for one frame.

    pos_m, vel_mps, acc_mps2: (N, 2). ids: N vehicle ids (only for error messages).
    Raises ValueError naming the two ids and the frame if two vehicles coincide.
    The loops are :func:`citf_core.features.kernels.pairwise_kernel`.
    """
    pos, vel, acc = (np.ascontiguousarray(a, dtype=np.float64) for a in (pos_m, vel_mps, acc_mps2))
    ttc, srp, drv, adjacency, dist, i, j = pairwise_kernel(
        pos,
        vel,
        acc,
        float(config.graph_radius_m),
        float(config.ttc_max_s),
        float(config.eps),
    )
    if i >= 0:
        raise ValueError(f"coincident vehicles {ids[i]} and {ids[j]} at frame {frame} (distance 0)")
    return PairwiseSafety(ttc, srp, drv, adjacency, dist)
