"""Constant-velocity and constant-acceleration baselines on hand-made tracks."""

from __future__ import annotations

from dataclasses import replace

import torch

from citf_core.model import ConstantAcceleration, ConstantVelocity, PhysicsConfig, predict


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
