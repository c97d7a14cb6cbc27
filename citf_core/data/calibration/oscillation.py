"""Speed oscillations (stop-and-go): swings of the smoothed speed between turning points.

The speed along the track is smoothed with a 1 s centred moving average; a turning point
is a maximum (minimum) that the speed then falls (rises) from by at least ``DELTA_MPS``
(a zig-zag filter), ignoring the track's first sample, which is not a turn. A swing is
the move between consecutive turning points; its amplitude is the peak-to-trough speed
difference (m/s), its period the time from a turning point to the next one of the same
kind (s). Tracks shorter than a period show none, so compare tables cut to one length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import pandas as pd

from citf_core.data.calibration.tracks import moving_average, track_starts

DELTA_MPS = 1.0
SMOOTH_S = 1.0


@dataclass(frozen=True)
class Swings:
    """Amplitudes (m/s) and periods (s) of all swings, and the observed track time (s)."""

    amplitudes_mps: np.ndarray
    periods_s: np.ndarray
    observed_s: float


@numba.njit(cache=True)
def _turning_points(
    v: np.ndarray, starts: np.ndarray, delta: float
) -> np.ndarray:  # pragma: no cover
    """Row index of every turning point, negative (``-i - 1``) for minima."""
    out = np.empty(len(v), dtype=np.int64)
    n = 0
    for k in range(len(starts) - 1):
        s, e = starts[k], starts[k + 1]
        if e - s < 2:
            continue
        hi, lo = s, s  # running extremes before the first turn
        mode = 0
        for i in range(s + 1, e):
            if mode == 0:
                if v[i] > v[hi]:
                    hi = i
                if v[i] < v[lo]:
                    lo = i
                if v[i] - v[lo] >= delta:
                    if lo != s:
                        out[n] = -lo - 1
                        n += 1
                    mode, hi = 1, i
                elif v[hi] - v[i] >= delta:
                    if hi != s:
                        out[n] = hi
                        n += 1
                    mode, lo = -1, i
            elif mode == 1:
                if v[i] > v[hi]:
                    hi = i
                elif v[hi] - v[i] >= delta:
                    out[n] = hi
                    n += 1
                    mode, lo = -1, i
            else:
                if v[i] < v[lo]:
                    lo = i
                elif v[i] - v[lo] >= delta:
                    out[n] = -lo - 1
                    n += 1
                    mode, hi = 1, i
        out[n] = -(2**62)  # track separator
        n += 1
    return out[:n]


def measure_swings(df: pd.DataFrame, dt_s: float) -> Swings:
    """Swings of every track of sorted canonical table ``df`` sampled every ``dt_s`` s."""
    if len(df) == 0:
        return Swings(np.zeros(0), np.zeros(0), 0.0)
    starts = track_starts(df)
    speed = np.hypot(df["vx"].to_numpy(), df["vy"].to_numpy())
    smooth = moving_average(speed, starts, max(1, round(SMOOTH_S / dt_s / 2)))
    points = _turning_points(smooth, starts, DELTA_MPS)
    t = df["t"].to_numpy()
    amplitudes, periods = [], []
    for group in np.split(points, np.flatnonzero(points == -(2**62)))[:-1]:
        group = group[group != -(2**62)]
        rows = np.where(group < 0, -group - 1, group)
        amplitudes.append(np.abs(np.diff(smooth[rows])))
        periods.append(t[rows[2:]] - t[rows[:-2]])
    observed = float(len(df) * dt_s)
    cat = np.concatenate
    return Swings(
        cat(amplitudes) if amplitudes else np.zeros(0),
        cat(periods) if periods else np.zeros(0),
        observed,
    )
