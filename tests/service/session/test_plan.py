"""A track plan and the call that makes it take their numbers by name."""

from __future__ import annotations

import numpy as np
import pytest

from service.session.observation import Observation
from service.session.plan import TrackPlan, plan_observation


def _observation() -> Observation:
    return Observation(vehicle_id="a", x_m=1.0, y_m=2.0, vx_mps=10.0, vy_mps=0.0, heading_rad=0.0)


def test_a_first_sighting_is_planned_by_name() -> None:
    plan = plan_observation(
        _observation(), 0.4, None, scene_tick=None, history_steps=16, dt_s=0.2, max_gap_s=1.0
    )
    assert plan.restart and plan.t_s == 0.4 and plan.ticks.tolist() == [2]
    np.testing.assert_array_equal(plan.values_now[:4], [1.0, 2.0, 10.0, 0.0])


def test_floats_that_could_swap_are_refused_by_position() -> None:
    with pytest.raises(TypeError):
        plan_observation(_observation(), 0.4, None, None, 16, 0.2, 1.0)  # type: ignore[call-arg]
    plan = plan_observation(
        _observation(), 0.4, None, scene_tick=None, history_steps=16, dt_s=0.2, max_gap_s=1.0
    )
    fields = [getattr(plan, name) for name in TrackPlan.__dataclass_fields__]
    with pytest.raises(TypeError):
        TrackPlan(*fields)  # type: ignore[call-arg]
