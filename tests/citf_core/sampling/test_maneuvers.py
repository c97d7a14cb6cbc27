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
    y = np.zeros(61)
    y[at:] = shift_m
    return y - y[30]


@pytest.mark.parametrize(
    "shift,at,expected",
    [(3.5, 40, LEFT), (-3.5, 40, RIGHT), (3.5, 20, LEFT), (1.0, 40, KEEP), (3.5, 55, KEEP)],
)
def test_lateral_from_displacement(shift: float, at: int, expected: int) -> None:
    assert lateral_label(_lateral(shift, at), NAN_LANES, 30, CFG) == expected


def test_lateral_from_lane_ids_uses_displacement_for_direction() -> None:
    lanes = np.full(61, 2.0)
    lanes[45:] = 1.0
    assert (
        lateral_label(_lateral(1.2, 45), lanes, 30, CFG) == LEFT
    )  # below 1.8 m, but a lane change
    assert lateral_label(_lateral(-3.0, 45), np.full(61, 2.0), 30, CFG) == KEEP  # lanes say keep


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
