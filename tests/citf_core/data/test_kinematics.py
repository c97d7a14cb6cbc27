"""The shared derivation of velocity, acceleration and heading from positions."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.data.kinematics import derive_kinematics, heading_from_velocity, wrap_angle


def test_quadratic_motion_is_recovered_exactly() -> None:
    dt = 0.1
    t = np.arange(50) * dt
    x = 5.0 + 20.0 * t + 0.5 * 1.5 * t**2  # a = 1.5 m/s²
    y = -3.0 * t  # vy = -3 m/s
    k = derive_kinematics(x, y, dt)
    np.testing.assert_allclose(k.vx_mps, 20.0 + 1.5 * t, atol=1e-9)
    np.testing.assert_allclose(k.vy_mps, -3.0, atol=1e-9)
    np.testing.assert_allclose(k.ax_mps2, 1.5, atol=1e-9)
    np.testing.assert_allclose(k.ay_mps2, 0.0, atol=1e-9)


def test_noise_is_smoothed_relative_to_plain_differences() -> None:
    rng = np.random.default_rng(0)
    dt = 0.1
    x = 15.0 * np.arange(200) * dt + rng.normal(0, 0.05, 200)
    k = derive_kinematics(x, np.zeros(200), dt)
    raw_acc = np.diff(x, 2) / dt**2
    assert np.std(k.ax_mps2) < 0.1 * np.std(raw_acc)
    assert abs(np.mean(k.vx_mps) - 15.0) < 0.05


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_short_tracks_give_finite_values(n: int) -> None:
    x = np.arange(n, dtype=float)
    k = derive_kinematics(x, np.zeros(n), 0.1)
    for arr in (k.vx_mps, k.vy_mps, k.ax_mps2, k.ay_mps2):
        assert arr.shape == (n,) and np.isfinite(arr).all()
    if n >= 2:
        np.testing.assert_allclose(k.vx_mps, 10.0)


def test_heading_is_held_while_stopped() -> None:
    vx = np.array([0.0, 5.0, 0.1, 0.0, 0.0, -5.0])
    vy = np.array([0.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    h = heading_from_velocity(vx, vy, default_rad=1.0)
    np.testing.assert_allclose(h, [np.pi / 4] * 5 + [np.pi])
    np.testing.assert_allclose(heading_from_velocity(np.zeros(3), np.zeros(3), 2.0), 2.0)


def test_wrap_angle_range() -> None:
    w = wrap_angle(np.array([-np.pi, np.pi, 3 * np.pi, 0.5 - 2 * np.pi]))
    np.testing.assert_allclose(w, [np.pi, np.pi, np.pi, 0.5])
