"""Constant-velocity, constant-acceleration and lane-following baselines on hand-made
tracks."""

from __future__ import annotations

from dataclasses import replace

import torch

from citf_core.model import ConstantAcceleration, ConstantVelocity, PhysicsConfig, predict
from citf_core.model.config import IDMConfig
from citf_core.model.physics import LaneFollowingIDM


def _track(make_batch, vx: float, ax: float):
    batch = make_batch(batch=2, agents=3)
    kin = batch.kinematics.clone()
    kin[:, 0, -1] = torch.tensor([0.0, 0.0, vx, 1.0, ax, 0.0])
    return replace(batch, kinematics=kin)


def test_constant_velocity(make_batch) -> None:
    pred = predict(ConstantVelocity(), _track(make_batch, vx=10.0, ax=2.0))
    t = torch.arange(1, 26) * 0.2
    assert torch.allclose(pred.mu_m[0, 0, :, 0], 10.0 * t)
    assert torch.allclose(pred.mu_m[0, 0, :, 1], 1.0 * t)
    assert pred.validity_errors() == [] and pred.n_modes == 1


def test_constant_acceleration(make_batch) -> None:
    pred = predict(ConstantAcceleration(), _track(make_batch, vx=10.0, ax=2.0))
    t = torch.arange(1, 26) * 0.2
    assert torch.allclose(pred.mu_m[1, 0, :, 0], 10.0 * t + t * t, atol=1e-5)


def test_spread_grows_linearly(make_batch) -> None:
    pred = predict(
        ConstantVelocity(PhysicsConfig(sigma0_m=0.5, sigma_growth_mps=1.0)), make_batch()
    )
    assert torch.allclose(pred.sigma_m[0, 0, :, 0], 0.5 + torch.arange(1, 26) * 0.2)
    assert torch.allclose(pred.lateral_prob, torch.full((3, 3), 1 / 3))


def _scene(make_batch, v_mps: float, leader: tuple[float, float, float] | None):
    """One target at the origin moving along x at v_mps for its whole history; optionally a
    leader (x_m, y_m, vx_mps) in slot 1, every other slot absent."""
    batch = make_batch(batch=1, agents=3)
    kin = torch.zeros_like(batch.kinematics)
    kin[0, 0, :, 2] = v_mps
    agents = torch.tensor([[True, leader is not None, False]])
    if leader is not None:
        kin[0, 1, :, 0], kin[0, 1, :, 1], kin[0, 1, :, 2] = leader
    seen = agents[:, :, None].expand_as(batch.history_mask).clone()
    return replace(batch, kinematics=kin, agent_mask=agents, history_mask=seen)


def test_idm_without_leader_keeps_its_speed(make_batch) -> None:
    pred = predict(LaneFollowingIDM(), _scene(make_batch, 15.0, None))
    t = torch.arange(1, 26) * 0.2
    assert torch.allclose(pred.mu_m[0, 0, :, 0], 15.0 * t, atol=1e-4)
    assert pred.validity_errors() == []


def test_idm_stops_behind_a_standing_leader(make_batch) -> None:
    pred = predict(LaneFollowingIDM(), _scene(make_batch, 15.0, (40.0, 0.3, 0.0)))
    x = pred.mu_m[0, 0, :, 0]
    c = IDMConfig()
    assert float(x[-1]) < 40.0 - c.vehicle_length_m - c.min_gap_m  # keeps its minimum gap
    assert float(x[-1] - x[-2]) / 0.2 < 3.0  # from 15 m/s to below 3 m/s by 5 s
    assert float(x[4]) < 15.0 * 1.0  # braking already in the first second
    # a vehicle in the next lane (3.5 m aside) is no leader
    free = predict(LaneFollowingIDM(), _scene(make_batch, 15.0, (40.0, 3.5, 0.0)))
    assert torch.allclose(free.mu_m[0, 0, :, 0], 15.0 * torch.arange(1, 26) * 0.2, atol=1e-4)


def test_idm_lateral_velocity_decays(make_batch) -> None:
    batch = _scene(make_batch, 15.0, None)
    kin = batch.kinematics.clone()
    kin[0, 0, -1, 3] = 1.0  # drifting left at 1 m/s now
    pred = predict(LaneFollowingIDM(), replace(batch, kinematics=kin))
    y = pred.mu_m[0, 0, :, 1]
    assert float(y[-1]) < IDMConfig().lateral_decay_s  # bounded by v * tau
    assert bool((y[1:] > y[:-1]).all())  # still moving left, ever slower
