"""Kinematic paths: CV/CTRV means, spreads along and across the motion, the sigma fit."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from citf_core.model import ConstantVelocity, predict
from citf_core.model.kinematic import (
    DEFAULT_SIGMA,
    MAX_TURN_RATE_RADPS,
    KinematicSigma,
    ctrv_paths,
    fit_sigma,
    heading_frame_errors,
    turn_rate_radps,
    world_spread,
)

T_S = np.arange(1, 26) * 0.2


def test_zero_turn_rate_is_constant_velocity_as_the_physics_baseline(make_batch) -> None:
    batch = make_batch()
    now = batch.kinematics[:, 0, -1].double().numpy()  # (B, 6) target frame
    paths = ctrv_paths(now[:, 0:2], now[:, 2:4], np.zeros(len(now)), np.zeros(len(now)), T_S)
    baseline = predict(ConstantVelocity(), batch).mu_m[:, 0].double().numpy()
    np.testing.assert_allclose(paths.xy_m, baseline, atol=1e-4)


def test_a_constant_turn_stays_on_its_circle_and_turns_its_yaw() -> None:
    speed, rate = 10.0, 0.2  # radius 50 m, centre (0, 50) for a start at the origin going +x
    p = ctrv_paths(np.zeros((1, 2)), np.array([[speed, 0.0]]), np.array([rate]),
                   np.array([np.nan]), T_S)  # fmt: skip
    radius = np.linalg.norm(p.xy_m[0] - np.array([0.0, 50.0]), axis=-1)
    np.testing.assert_allclose(radius, 50.0, atol=1e-9)
    np.testing.assert_allclose(p.yaw_rad[0], rate * T_S)
    np.testing.assert_allclose(np.linalg.norm(p.xy_m[0, 0]), speed * 0.2, rtol=1e-3)  # chord


def test_spread_grows_with_the_horizon_and_is_wider_along_the_motion() -> None:
    p = ctrv_paths(np.zeros((1, 2)), np.array([[20.0, 0.0]]), np.zeros(1), np.array([np.nan]), T_S)
    assert (np.diff(p.sigma_x_m[0]) > 0).all() and (np.diff(p.sigma_y_m[0]) > 0).all()
    assert (p.sigma_x_m[0] > p.sigma_y_m[0]).all()  # x is along the motion here
    np.testing.assert_allclose(p.rho, 0.0, atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.3, np.pi / 2, -2.0])
def test_world_spread_is_the_rotated_covariance(yaw: float) -> None:
    along, across = np.array([3.0]), np.array([1.0])
    sx, sy, rho = world_spread(along, across, np.array([yaw]))
    r = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    cov = r @ np.diag([9.0, 1.0]) @ r.T
    np.testing.assert_allclose([sx[0] ** 2, sy[0] ** 2, rho[0] * sx[0] * sy[0]],
                               [cov[0, 0], cov[1, 1], cov[0, 1]], atol=1e-12)  # fmt: skip


def test_a_standing_target_is_oriented_by_its_heading() -> None:
    p = ctrv_paths(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.array([np.pi / 2, np.nan]),
                   T_S)  # fmt: skip
    np.testing.assert_allclose(p.xy_m, 0.0)
    np.testing.assert_allclose(p.yaw_rad[0], np.pi / 2)
    assert (p.sigma_y_m[0] > p.sigma_x_m[0]).all()  # along the heading: y
    np.testing.assert_allclose(p.yaw_rad[1], 0.0)  # no heading, no motion: the x axis


def test_turn_rate_from_the_first_and_last_observed_velocity() -> None:
    v = np.array([[[10.0, 0.0], [0.0, 0.0], [10 * np.cos(0.1), 10 * np.sin(0.1)]]])
    mask = np.array([[True, False, True]])
    np.testing.assert_allclose(turn_rate_radps(v, mask, 0.2), [0.1 / 0.4])


@pytest.mark.parametrize(
    ("v", "mask", "expected"),
    [
        ([[10.0, 0.0], [10.0, 0.0]], [False, True], 0.0),  # one step: no turn
        ([[1.0, 0.0], [0.0, 1.0]], [True, True], 0.0),  # too slow to mean a turn
        ([[10.0, 0.0], [0.0, 10.0]], [True, True], MAX_TURN_RATE_RADPS),  # clipped
        ([[10.0, 0.0], [0.0, -10.0]], [True, True], -MAX_TURN_RATE_RADPS),
    ],
)
def test_turn_rate_edge_cases(v: list, mask: list, expected: float) -> None:
    rate = turn_rate_radps(np.array([v]), np.array([mask]), 0.2)
    np.testing.assert_allclose(rate, [expected])


def test_errors_split_along_and_across_the_motion() -> None:
    pred = np.zeros((2, 1, 2))
    true = np.array([[[1.0, 2.0]], [[1.0, 2.0]]])
    along, across = heading_frame_errors(pred, true, np.array([[0.0, 5.0], [0.1, 0.0]]))
    np.testing.assert_allclose(along[:, 0], [2.0, 1.0])  # moving +y; too slow: x axis
    np.testing.assert_allclose(across[:, 0], [-1.0, 2.0])


def test_fit_recovers_the_spread_it_was_made_from() -> None:
    truth = KinematicSigma(0.2, 0.5, 0.25, 0.1, 0.3, 0.05)
    along, across = truth.along_across_m(T_S)
    fit = fit_sigma(T_S, along, across)
    for a, b in zip(fit.along_across_m(T_S), (along, across), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-6)


def test_fit_keeps_the_terms_non_negative() -> None:
    fit = fit_sigma(T_S, 3.0 - 0.2 * T_S, 0.5 + 0 * T_S)  # shrinking: a negative term unfit
    assert min(vars(fit).values()) >= 0
    np.testing.assert_allclose(fit.along_across_m(T_S)[1], 0.5, rtol=1e-6)
    assert fit.along_growth_mps < 1e-6 or fit.along_curve_mps2 < 1e-6


@pytest.mark.parametrize("bad", [{"along0_m": 0.0}, {"across_growth_mps": -1.0},
                                 {"along_curve_mps2": float("nan")}])  # fmt: skip
def test_sigma_refuses_bad_terms(bad: dict) -> None:
    values = {**vars(DEFAULT_SIGMA), **bad}
    with pytest.raises(ValueError, match=next(iter(bad))):
        KinematicSigma(**values)


def test_kinematic_paths_refuse_mismatched_shapes() -> None:
    p = ctrv_paths(np.zeros((1, 2)), np.ones((1, 2)), np.zeros(1), np.zeros(1), T_S)
    with pytest.raises(ValueError, match="rho"):
        type(p)(p.xy_m, p.yaw_rad, p.sigma_x_m, p.sigma_y_m, p.rho[:, :3])


def test_torch_is_not_needed_for_the_paths() -> None:
    p = ctrv_paths(np.zeros((1, 2)), np.ones((1, 2)), np.zeros(1), np.zeros(1), T_S)
    assert not any(isinstance(v, torch.Tensor) for v in vars(p).values())
