"""Maneuver labels on hand-made tracks."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.sampling import SamplerConfig
from citf_core.sampling.maneuvers import (
    ACCELERATE,
    BRAKE,
    CONSTANT,
    KEEP,
    LEFT,
    RIGHT,
    lateral_label,
    longitudinal_label,
)

CFG = SamplerConfig()
NAN_LANES = np.full(61, np.nan)


def _lateral(shift_m: float, at: int) -> np.ndarray:
    """(61, 2) a track at 20 m/s along x that moves sideways by shift_m over 1 s from
    step ``at`` (a lane change: the heading turns by about 10 degrees at most)."""
    t = np.arange(61) * CFG.dt_s
    y = shift_m * np.clip((t - at * CFG.dt_s) / 1.0, 0.0, 1.0)
    xy = np.stack([20.0 * t, y], axis=1)
    return xy - xy[30]


def _turn(deg: float, at: int) -> np.ndarray:
    """(61, 2) a track at 10 m/s whose heading turns by ``deg`` on a 15 m radius from step
    ``at`` on (an intersection turn), in the frame of step 30."""
    step = 10.0 * CFG.dt_s
    heading = np.zeros(61)
    turning = np.arange(61) >= at
    rate = step / 15.0 * np.sign(deg)
    heading[turning] = np.minimum(np.abs(rate) * np.cumsum(turning)[turning], np.radians(abs(deg)))
    heading = heading * np.sign(deg)
    xy = np.cumsum(np.stack([np.cos(heading), np.sin(heading)], 1) * step, axis=0)
    xy = xy - xy[30]
    c, s = np.cos(-heading[30]), np.sin(-heading[30])
    return xy @ np.array([[c, -s], [s, c]]).T


@pytest.mark.parametrize(
    "shift,at,expected",
    [(3.5, 40, LEFT), (-3.5, 40, RIGHT), (3.5, 20, LEFT), (1.0, 40, KEEP), (3.5, 55, KEEP)],
)
def test_lateral_from_displacement(shift: float, at: int, expected: int) -> None:
    assert lateral_label(_lateral(shift, at), NAN_LANES, 30, CFG) == expected


def test_lateral_from_lane_ids_takes_their_direction() -> None:
    lanes = np.full(61, 2.0)
    lanes[45:] = 1.0
    assert (
        lateral_label(_lateral(1.2, 45), lanes, 30, CFG) == LEFT
    )  # below 1.8 m, but a lane change
    assert lateral_label(_lateral(-3.0, 45), np.full(61, 2.0), 30, CFG) == KEEP  # lanes say keep
    # a frame a few degrees off makes a move to lane 1 (left) look like a drift right
    off = _lateral(1.2, 45) @ np.array([[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]])
    assert off[-1, 1] < 0 and lateral_label(off, lanes, 30, CFG) == LEFT


def test_a_lane_id_change_without_a_sideways_move_is_keep() -> None:
    renumbered = np.where(np.arange(61) > 40, 3.0, 2.0)  # a lane added on the left ahead
    assert lateral_label(_lateral(0.3, 45), renumbered, 30, CFG) == KEEP
    assert lateral_label(_lateral(-3.4, 45), renumbered, 30, CFG) == RIGHT


@pytest.mark.parametrize(
    "deg,at,expected", [(90, 35, LEFT), (-90, 35, RIGHT), (90, 15, LEFT), (30, 35, KEEP)]
)
def test_turns_are_labelled_by_their_direction_whatever_the_lanes(
    deg: float, at: int, expected: int
) -> None:
    same_lane = np.full(61, 1.0)  # an intersection lanelet that inherited the approach's lane
    other_lane = np.where(np.arange(61) > 40, 3.0, 1.0)  # or a cross street's lane 3
    for lanes in (same_lane, other_lane, NAN_LANES):
        label = lateral_label(_turn(deg, at), lanes, 30, CFG)
        if expected == KEEP and lanes is not same_lane:
            continue  # a slight bend that changes lanes is a lane change
        assert label == expected


def test_mirrored_turn_swaps_left_and_right() -> None:
    xy = _turn(75, 32)
    assert lateral_label(xy, NAN_LANES, 30, CFG) == LEFT
    assert lateral_label(xy * np.array([1.0, -1.0]), NAN_LANES, 30, CFG) == RIGHT


@pytest.mark.parametrize("v_future,expected", [(20.0, CONSTANT), (10.0, BRAKE), (30.0, ACCELERATE)])
def test_longitudinal_ratio(v_future: float, expected: int) -> None:
    x = np.concatenate(
        [np.arange(16) * 0.2 * 20.0, 15 * 0.2 * 20.0 + np.arange(1, 26) * 0.2 * v_future]
    )
    xy = np.stack([x, np.zeros_like(x)], axis=1)
    assert longitudinal_label(xy, 15, CFG) == expected


def test_standing_vehicle_is_constant_and_short_future_is_used() -> None:
    assert longitudinal_label(np.zeros((41, 2)), 15, CFG) == CONSTANT
    x = np.concatenate([np.arange(16) * 4.0, 60 + np.arange(1, 4) * 1.0])
    assert longitudinal_label(np.stack([x, 0 * x], 1), 15, CFG) == BRAKE
    with pytest.raises(ValueError):
        longitudinal_label(np.zeros((16, 2)), 15, CFG)


@pytest.mark.parametrize("v_future,expected", [(20.0, CONSTANT), (10.0, BRAKE), (30.0, ACCELERATE)])
def test_a_young_track_compares_with_the_history_it_has(v_future: float, expected: int) -> None:
    x = np.concatenate(
        [np.arange(6) * 0.2 * 20.0, 5 * 0.2 * 20.0 + np.arange(1, 26) * 0.2 * v_future]
    )
    assert longitudinal_label(np.stack([x, 0 * x], 1), 5, CFG) == expected
    with pytest.raises(ValueError, match="one past"):
        longitudinal_label(np.stack([x, 0 * x], 1), 0, CFG)
