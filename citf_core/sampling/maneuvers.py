"""Maneuver labels (3 lateral x 3 longitudinal) of a target at its current step.

Lateral: the direction the path takes. A turn (the path's heading turns by at least
turn_threshold_deg within +-maneuver_window_s: at intersections) is left or right by the
sign of that turn, whatever the lane ids say, since lanes of two roads cannot be compared.
Otherwise, where lane ids are known, a lane change within that window (as in the NGSIM
preprocessing of CS-LSTM) with a sideways move of at least lane_change_min_m, its direction
from the ids (the canonical table's 1 = leftmost in the direction of travel); where they
are not, a lateral displacement of at least lateral_threshold_m in the target frame, its
direction from the displacement (left = +y of the target frame, counter-clockwise).
Longitudinal: v_future / v_history, the mean speeds over the future
(up to 5 s) and the history (3 s): below brake_ratio brake, above accelerate_ratio
accelerate, else constant; a vehicle slow in both windows keeps constant speed.
"""

from __future__ import annotations

import numpy as np

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS
from citf_core.sampling.config import SamplerConfig

KEEP, LEFT, RIGHT = (LATERAL_MANEUVERS.index(n) for n in ("keep", "left", "right"))
CONSTANT, BRAKE, ACCELERATE = (
    LONGITUDINAL_MANEUVERS.index(n) for n in ("constant", "brake", "accelerate")
)
SLOW_MPS = 0.5  # below this in both windows a vehicle is standing, not braking
PATH_SPAN_STEPS = 2  # +-0.4 s: position noise of ~0.2 m gives a few degrees over it
MIN_PATH_STEP_M = 1.0  # over that span; below it a heading is noise


def _path_heading_rad(xy_m: np.ndarray, step: int) -> float:
    """Heading of the path at ``step`` in the target frame (0 = the current heading), from
    the points PATH_SPAN_STEPS before and after; 0 where the vehicle stands (moved less
    than MIN_PATH_STEP_M)."""
    d = xy_m[min(step + PATH_SPAN_STEPS, len(xy_m) - 1)] - xy_m[max(step - PATH_SPAN_STEPS, 0)]
    if np.hypot(d[0], d[1]) < MIN_PATH_STEP_M:
        return 0.0
    return float(np.arctan2(d[1], d[0]))


def turn_rad(xy_m: np.ndarray, now: int, config: SamplerConfig) -> float:
    """The larger (by magnitude) of the heading changes from -maneuver_window_s to now and
    from now to +maneuver_window_s; positive is a left turn. xy_m: (T, 2) target frame."""
    m = config.maneuver_steps
    lb, ub = max(now - m, 0), min(now + m, xy_m.shape[0] - 1)
    here = _path_heading_rad(xy_m, now)
    future = np.angle(np.exp(1j * (_path_heading_rad(xy_m, ub) - here)))
    past = np.angle(np.exp(1j * (here - _path_heading_rad(xy_m, lb))))
    return float(future if abs(future) >= abs(past) else past)


def lateral_label(xy_m: np.ndarray, lane: np.ndarray, now: int, config: SamplerConfig) -> int:
    """Index into LATERAL_MANEUVERS for one track.

    xy_m: (T, 2) the track's positions in the target frame (the origin now).
    lane: (T,) lane ids as float, NaN where unknown. now: the current step index.
    """
    turn = turn_rad(xy_m, now, config)
    if abs(turn) >= np.radians(config.turn_threshold_deg):
        return LEFT if turn > 0 else RIGHT
    lateral_m = xy_m[:, 1]
    m = config.maneuver_steps
    lb, ub = max(now - m, 0), min(now + m, lateral_m.size - 1)
    future, past = lateral_m[ub] - lateral_m[now], lateral_m[now] - lateral_m[lb]
    lanes = lane[[lb, now, ub]]
    if np.isfinite(lanes).all():
        # a lane id that changes while the vehicle hardly moves sideways is the map's
        # numbering changing (lanes added or dropped at an intersection), not a lane change
        # the direction from the ids (1 = leftmost): a few degrees of heading noise in the
        # target frame turn 30 m of travel into metres of apparent sideways motion
        if lanes[2] != lanes[1] and abs(future) >= config.lane_change_min_m:
            return LEFT if lanes[2] < lanes[1] else RIGHT
        if lanes[1] != lanes[0] and abs(past) >= config.lane_change_min_m:
            return LEFT if lanes[1] < lanes[0] else RIGHT
        return KEEP
    shift = future if abs(future) >= abs(past) else past
    if abs(shift) < config.lateral_threshold_m:
        return KEEP
    return LEFT if shift > 0 else RIGHT


def longitudinal_label(xy_m: np.ndarray, now: int, config: SamplerConfig) -> int:
    """Index into LONGITUDINAL_MANEUVERS for one track with positions xy_m (T, 2).

    v_history is over the last history_steps points up to ``now``, or over all of them
    where the track is younger (a short-history window); the future may be short.
    """
    start = max(now - (config.history_steps - 1), 0)
    end = min(now + config.future_steps, xy_m.shape[0] - 1)
    if start == now or end <= now:
        raise ValueError("a longitudinal label needs one past and one future point")
    v_hist = np.linalg.norm(xy_m[now] - xy_m[start]) / ((now - start) * config.dt_s)
    v_fut = np.linalg.norm(xy_m[end] - xy_m[now]) / ((end - now) * config.dt_s)
    if max(v_hist, v_fut) < SLOW_MPS:
        return CONSTANT
    ratio = v_fut / max(v_hist, 1e-9)
    if ratio < config.brake_ratio:
        return BRAKE
    if ratio > config.accelerate_ratio:
        return ACCELERATE
    return CONSTANT
