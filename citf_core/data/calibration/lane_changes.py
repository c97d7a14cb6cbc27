"""Lane changes: lane-id steps that come with a lateral movement, and their durations.

A lane change is a step of ``lane_id`` between consecutive known samples of a track that
moves the vehicle at least ``MIN_SHIFT_M`` sideways within ``WINDOW_S`` either side of
the step and turns it by at most ``SAME_WAY_RAD`` over that window. Other steps are
renumberings: a lane opening on the left, a lanelet map's seam, or a turn onto another
road. Sideways is across the road direction at the step: the circular mean heading of
the other vehicles of that instant within ``NEIGHBOUR_M`` driving the same way (so the
vehicle's own turn towards the new lane does not bias it); alone, its own heading.

The duration is the time the lateral speed towards the new lane (0.5 s moving average)
stays above ``LATERAL_MPS`` around the step; a movement that runs into the track's or
window's end is censored and has no duration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from citf_core.data.calibration.tracks import moving_average, track_starts
from citf_core.data.kinematics import wrap_angle

WINDOW_S = 5.0
MIN_SHIFT_M = 1.0
LATERAL_MPS = 0.2
NEIGHBOUR_M = 60.0
SAME_WAY_RAD = 0.35


@dataclass(frozen=True)
class LaneChanges:
    """Counts of lane-id steps and the durations (s) of the uncensored lane changes."""

    lane_changes: int
    renumberings: int
    censored: int
    durations_s: np.ndarray


def lane_id_steps(df: pd.DataFrame, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows where the lane id differs from the track's previous known one, and the step's
    sign (+1 = to a higher id, i.e. to the right)."""
    lane = pd.Series(df["lane_id"].astype("float64").to_numpy())
    track = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    previous = lane.groupby(track).ffill().groupby(track).shift(1).to_numpy()
    now = lane.to_numpy()
    step = ~np.isnan(now) & ~np.isnan(previous) & (now != previous)
    rows = np.flatnonzero(step)
    return rows, np.sign(now[rows] - previous[rows])


def _road_heading(
    xyh: np.ndarray, frames: np.ndarray, order: np.ndarray, bounds: np.ndarray, row: int
) -> float:
    """Mean heading (rad) of the same-way vehicles near ``row`` at its instant.

    ``xyh`` is ``(3, N)``: x, y, heading; ``order`` sorts rows by ``frames`` and
    ``bounds[f]:bounds[f + 1]`` is frame ``f``'s slice of it.
    """
    f = frames[row]
    others = order[bounds[f] : bounds[f + 1]]
    x, y, h = xyh
    near = (np.hypot(x[others] - x[row], y[others] - y[row]) < NEIGHBOUR_M) & (others != row)
    near &= np.abs(wrap_angle(h[others] - h[row])) < SAME_WAY_RAD
    if not near.any():
        return float(h[row])
    return float(np.arctan2(np.sin(h[others[near]]).mean(), np.cos(h[others[near]]).mean()))


def measure_lane_changes(df: pd.DataFrame, dt_s: float) -> LaneChanges:
    """Lane changes of sorted canonical table ``df`` sampled every ``dt_s`` s."""
    if len(df) == 0:
        return LaneChanges(0, 0, 0, np.zeros(0))
    starts = track_starts(df)
    rows, signs = lane_id_steps(df, starts)
    frames = pd.factorize(pd.MultiIndex.from_arrays([df["recording"], df["t"].round(3)]))[0]
    order = np.argsort(frames, kind="stable")
    bounds = np.searchsorted(frames[order], np.arange(frames.max() + 2))
    xyh = df[["x", "y", "heading"]].to_numpy().T
    track_of = np.searchsorted(starts, rows, side="right") - 1
    x, y, vx, vy = (df[c].to_numpy() for c in ("x", "y", "vx", "vy"))
    half = max(1, round(WINDOW_S / dt_s))
    counts = {"lc": 0, "renumbered": 0, "censored": 0}
    durations = []
    for row, sign, track in zip(rows, signs, track_of, strict=True):
        lo, hi = max(starts[track], row - half), min(starts[track + 1], row + half + 1)
        if abs(wrap_angle(xyh[2, hi - 1] - xyh[2, lo])) > SAME_WAY_RAD:
            counts["renumbered"] += 1
            continue
        theta = _road_heading(xyh, frames, order, bounds, row)
        left = np.array([-np.sin(theta), np.cos(theta)])
        toward = -sign  # a higher lane id is to the right: towards -left
        u = toward * (left[0] * x[lo:hi] + left[1] * y[lo:hi])
        if u[-1] - u[0] < MIN_SHIFT_M:
            counts["renumbered"] += 1
            continue
        counts["lc"] += 1
        v_lat = toward * (left[0] * vx[lo:hi] + left[1] * vy[lo:hi])
        v_lat = moving_average(v_lat, np.array([0, hi - lo]), max(1, round(0.25 / dt_s)))
        moving = v_lat > LATERAL_MPS
        k = row - lo
        if not moving[k]:
            counts["censored"] += 1  # no lateral motion at the step: duration unknown
            continue
        a = k - np.argmin(moving[k::-1]) + 1 if not moving[: k + 1].all() else 0
        b = k + np.argmin(moving[k:]) - 1 if not moving[k:].all() else hi - lo - 1
        if a == 0 or b == hi - lo - 1:
            counts["censored"] += 1
            continue
        durations.append((b - a + 1) * dt_s)
    return LaneChanges(
        counts["lc"],
        counts["renumbered"],
        counts["censored"],
        np.asarray(durations, dtype=np.float64),
    )
