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


def _check_coincident(dist_sq: FloatArray, ids: Sequence[object] | np.ndarray, frame: int) -> None:
    n = dist_sq.shape[0]
    if np.count_nonzero(dist_sq == 0.0) > n:  # more zeros than the diagonal
        zero = dist_sq == 0.0
        np.fill_diagonal(zero, False)
        i, j = np.argwhere(zero)[0]
        raise ValueError(f"coincident vehicles {ids[i]} and {ids[j]} at frame {frame} (distance 0)")


def _diff(values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(N, 2) -> the (N, N) x and y components of values_i - values_j."""
    x, y = values[:, 0], values[:, 1]
    return x[:, None] - x[None, :], y[:, None] - y[None, :]


def _min_ratio(num: FloatArray, den: FloatArray, mask: np.ndarray) -> FloatArray:
    """(N,) min over j of num/den where mask, +inf where a row has none."""
    ratio = np.full(num.shape, np.inf)
    np.divide(num, den, out=ratio, where=mask)
    return ratio.min(axis=1, initial=np.inf)


def pairwise_safety(
    pos_m: FloatArray,
    vel_mps: FloatArray,
    acc_mps2: FloatArray,
    config: FeatureConfig,
    ids: Sequence[object] | np.ndarray,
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
    dist_sq = dx * dx + dy * dy
    _check_coincident(dist_sq, ids, frame)
    dist = np.sqrt(dist_sq)
    adjacency = dist <= config.graph_radius_m
    np.fill_diagonal(adjacency, False)
    pv = dx * dvx + dy * dvy  # dp . dv: negative while closing in
    pa = dx * dax + dy * day
    closing = adjacency & (pv < 0.0)
    # TTC_ij = -d / (pv / d) = -d^2 / pv, finite only while closing in.
    ttc = np.minimum(config.ttc_max_s, _min_ratio(-dist_sq, pv, closing))
    # R = exp(-q) is largest where q is smallest, and q > 0 exactly where dp . dv < 0, so
    # srp = exp(-min q) over the neighbours with q > 0 (exp(-inf) = 0 when there is none).
    dv_sq = dvx * dvx + dvy * dvy
    srp = np.exp(-_min_ratio(-pv, dv_sq, closing & (dv_sq > config.eps)))
    da_sq = dax * dax + day * day
    drv = np.exp(-_min_ratio(-pa, da_sq, adjacency & (pa < 0.0) & (da_sq > config.eps)))
    return PairwiseSafety(ttc, srp, drv, adjacency, dist)
