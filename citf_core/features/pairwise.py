"""Per-frame pairwise quantities and the safety indices that need no history.

Everything here works on one frame of N vehicles; arrays are (N, 2) in SI units,
world frame. See FEATURES.md, "Per pair, per frame".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from citf_core.features.config import FeatureConfig

FloatArray = np.ndarray


@dataclass(frozen=True)
class PairwiseSafety:
    """Per-vehicle instantaneous safety values and the interaction graph of one frame.

    ttc_s: (N,) min(ttc_max, min TTC over neighbours).
    srp: (N,) max R_ij over neighbours (0 without neighbours).
    drv: (N,) max Ṙ_ij over neighbours (0 without neighbours).
    adjacency: (N, N) bool, True where 0 < d_ij <= r (no self loops).
    distance_m: (N, N) float, d_ij.
    """

    ttc_s: FloatArray
    srp: FloatArray
    drv: FloatArray
    adjacency: np.ndarray
    distance_m: FloatArray


def _check_coincident(distance_m: FloatArray, ids: Sequence[object], frame: int) -> None:
    n = distance_m.shape[0]
    zero = distance_m == 0.0
    zero[np.diag_indices(n)] = False
    if zero.any():
        i, j = np.argwhere(zero)[0]
        raise ValueError(
            f"coincident vehicles {ids[i]} and {ids[j]} at frame {frame} (distance 0)"
        )


def _diff(values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(N, 2) -> the (N, N) x and y components of values_i - values_j."""
    x, y = values[:, 0], values[:, 1]
    return x[:, None] - x[None, :], y[:, None] - y[None, :]


def _exp_rate(num: FloatArray, den_sq: FloatArray, eps: float) -> FloatArray:
    """exp(-q) where q = num / den_sq > 0, else 0; q = 0 when den_sq <= eps."""
    safe = den_sq > eps
    q = np.where(safe, num / np.where(safe, den_sq, 1.0), 0.0)
    return np.where(q > 0.0, np.exp(-np.maximum(q, 0.0)), 0.0)


def pairwise_safety(
    pos_m: FloatArray,
    vel_mps: FloatArray,
    acc_mps2: FloatArray,
    config: FeatureConfig,
    ids: Sequence[object],
    frame: int,
) -> PairwiseSafety:
    """TTC, SRP and DRV per vehicle, and the r-neighbourhood graph, for one frame.

    pos_m, vel_mps, acc_mps2: (N, 2). ids: N vehicle ids (only for error messages).
    Raises ValueError naming the two ids and the frame if two vehicles coincide.
    """
    # Component-wise (N, N) arrays: cheaper than (N, N, 2) einsums at scene sizes.
    dx, dy = _diff(pos_m)
    dvx, dvy = _diff(vel_mps)
    dax, day = _diff(acc_mps2)
    dist = np.sqrt(dx * dx + dy * dy)
    _check_coincident(dist, ids, frame)
    adjacency = dist <= config.graph_radius_m
    np.fill_diagonal(adjacency, False)
    pv = dx * dvx + dy * dvy
    pa = dx * dax + dy * day
    safe_dist = np.where(adjacency, dist, 1.0)
    d_rate = pv / safe_dist
    approaching = adjacency & (d_rate < 0.0)
    ttc_pair = np.where(approaching, -safe_dist / np.where(approaching, d_rate, -1.0), np.inf)
    ttc = np.minimum(config.ttc_max_s, ttc_pair.min(axis=1, initial=np.inf))
    r = _exp_rate(-pv, dvx * dvx + dvy * dvy, config.eps)
    r_dot = _exp_rate(-pa, dax * dax + day * day, config.eps)
    srp = np.where(adjacency, r, 0.0).max(axis=1, initial=0.0)
    drv = np.where(adjacency, r_dot, 0.0).max(axis=1, initial=0.0)
    return PairwiseSafety(ttc, srp, drv, adjacency, dist)
