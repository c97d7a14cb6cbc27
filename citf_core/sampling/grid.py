"""Resampling observations onto the model's time grid ``t = k * dt``.

One function does it for both users: the sample maker passes a whole track, the service
passes its last observation and the new one. A grid point on a sample takes that sample;
one between two samples is interpolated linearly between them; so both callers give the
same numbers bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

# A grid point this fraction of a step outside a track's ends still counts as inside, so
# rounding in time stamps (0.1 s is not exact in binary) does not lose end points.
EDGE_TOL = 1e-6


def grid_range(t_first_s: float, t_last_s: float, dt_s: float) -> tuple[int, int]:
    """First and last grid index k (inclusive) with k * dt inside [t_first, t_last]."""
    return (
        math.ceil(t_first_s / dt_s - EDGE_TOL),
        math.floor(t_last_s / dt_s + EDGE_TOL),
    )


def resample(
    t_s: np.ndarray, values: np.ndarray, dt_s: float, k_after: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Grid indices and linearly interpolated values of one track.

    t_s: (T,) strictly increasing times. values: (T, C). Returns k (G,) int64 and (G, C)
    values at t = k * dt for every grid point inside the track (after ``k_after`` when
    given, which is how the service extends a track by one observation).
    """
    k0, k1 = grid_range(float(t_s[0]), float(t_s[-1]), dt_s)
    if k_after is not None:
        k0 = max(k0, k_after + 1)
    k = np.arange(k0, k1 + 1, dtype=np.int64)
    if k.size == 0:
        return k, np.zeros((0, values.shape[1]))
    if t_s.size == 1:
        return k, np.repeat(values[:1], k.size, axis=0)
    if t_s.size == 2 and values.dtype == np.float64:
        return k, _between_two(float(t_s[0]), float(t_s[1]), values, k, dt_s)
    return k, _interpolate(t_s, values, k, dt_s)


def _interpolate(t_s: np.ndarray, values: np.ndarray, k: np.ndarray, dt_s: float) -> np.ndarray:
    """Values (T, C) of a track with T >= 2 samples at the grid points k (G,) -> (G, C)."""
    g = k * dt_s
    j = np.clip(np.searchsorted(t_s, g, side="left") - 1, 0, t_s.size - 2)
    w = ((g - t_s[j]) / (t_s[j + 1] - t_s[j]))[:, None]
    out = values[j] + w * (values[j + 1] - values[j])
    # A grid point on a sample (within EDGE_TOL) takes the sample itself, whichever
    # interval the search put it in: that keeps whole-track and pairwise calls identical.
    tol = EDGE_TOL * dt_s
    on_lo, on_hi = np.abs(g - t_s[j]) <= tol, np.abs(g - t_s[j + 1]) <= tol
    out[on_lo] = values[j][on_lo]
    out[on_hi] = values[j + 1][on_hi]
    return out


def _between_two(
    t0_s: float, t1_s: float, values: np.ndarray, k: np.ndarray, dt_s: float
) -> np.ndarray:
    """:func:`resample` of a two-sample track (the service's case: a vehicle's last
    observation and its new one), point by point: the general path's arithmetic in the
    same order, so the same numbers, without its searches and masks (it runs once per
    vehicle and snapshot). values (2, C) float64 -> (G, C)."""
    tol = EDGE_TOL * dt_s
    v0, v1 = values[0], values[1]
    step = v1 - v0
    out = np.empty((k.size, values.shape[1]))
    for i, kk in enumerate(k.tolist()):
        g = kk * dt_s
        if abs(g - t1_s) <= tol:  # the general path writes the upper sample last
            out[i] = v1
        elif abs(g - t0_s) <= tol:
            out[i] = v0
        else:
            out[i] = v0 + ((g - t0_s) / (t1_s - t0_s)) * step
    return out
