"""Windowed sums and time derivatives shared by the batch and incremental paths.

The cumulative quantities (tet, tit, degree) are sliding-window sums. To make the
incremental O(1) update (add the new frame, drop the expired one) give *bit-identical*
results to a from-scratch batch sum, every summed term is an integer: tet counts critical
frames, degree counts neighbours, and tit's term dt-free (TTC* - ttc) is held in fixed
point with 2^-e resolution (e <= 52, chosen so a full window cannot overflow int64; the
rounding error is at most 2^-(e+1) s per frame). Integer sums are exact and associative,
so the order in which the two paths add and subtract cannot change the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from citf_core.features.config import FeatureConfig


@dataclass(frozen=True)
class WindowSpec:
    """Frame window and fixed-point scale of one (config, dt) pair."""

    dt_s: float
    frames: int  # W: the window holds frames k-W .. k
    tit_exponent: int  # e: tit terms are integers in units of 2^-e s

    @staticmethod
    def of(config: FeatureConfig, dt_s: float) -> WindowSpec:
        """The window of ``config`` on a grid of step ``dt_s``."""
        frames = config.window_frames(dt_s)
        # (W + 1) terms of at most TTC* each must stay below 2^62.
        bound = math.log2((frames + 1) * config.ttc_star_s)
        return WindowSpec(dt_s, frames, min(52, math.floor(62 - bound) - 1))


@dataclass(frozen=True)
class InstantTerms:
    """One frame's integer terms of the window sums, each (N,) int64."""

    critical: np.ndarray  # delta: 1 where ttc <= TTC*
    tit_fixed: np.ndarray  # delta * (TTC* - ttc) in units of 2^-e s
    degree: np.ndarray  # |N_i|


def instant_terms(
    ttc_s: np.ndarray, n_neighbors: np.ndarray, config: FeatureConfig, spec: WindowSpec
) -> InstantTerms:
    """The integer terms that frame k adds to tet, tit and degree; inputs (N,)."""
    critical = ttc_s <= config.ttc_star_s
    scaled = np.rint((config.ttc_star_s - ttc_s) * 2.0**spec.tit_exponent)
    tit_fixed = np.where(critical, scaled, 0.0).astype(np.int64)
    return InstantTerms(critical.astype(np.int64), tit_fixed, n_neighbors.astype(np.int64))


def window_values(
    count: np.ndarray, tit_fixed: np.ndarray, degree: np.ndarray, spec: WindowSpec
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tet_s, tit_s2, cumulative degree) from the integer window sums, each (N,)."""
    tet = spec.dt_s * count.astype(np.float64)
    tit = spec.dt_s * (tit_fixed.astype(np.float64) * 2.0**-spec.tit_exponent)
    return tet, tit, degree.astype(np.float64)


def behaviour_criteria(
    c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, has1: np.ndarray, has2: np.ndarray, dt_s: float
) -> np.ndarray:
    """bmi, bti, bci of six centralities: (N, 6) values at k, k-1, k-2 -> (N, 18).

    has1: (N,) bool, vehicle present at k-1; has2: present at k-1 and k-2. Columns are
    bmi_*, bti_*, bci_* each over the six centralities, the order of BEHAVIOUR_NAMES.
    """
    bmi = np.abs(c0)
    bti = np.where(has1[:, None], np.abs((c0 - c1) / dt_s), 0.0)
    bci = np.where(has2[:, None], np.abs((c0 - 2.0 * c1 + c2) / (dt_s * dt_s)), 0.0)
    return np.concatenate([bmi, bti, bci], axis=1)


def assemble(
    ttc_s: np.ndarray,
    tet_s: np.ndarray,
    tit_s2: np.ndarray,
    srp: np.ndarray,
    drv: np.ndarray,
    behaviour: np.ndarray,
) -> np.ndarray:
    """The (N, 23) feature rows in FEATURE_NAMES order from (N,) safety and (N, 18) behaviour."""
    return np.concatenate([np.stack([ttc_s, tet_s, tit_s2, srp, drv], axis=1), behaviour], axis=1)
