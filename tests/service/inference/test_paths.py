"""world_paths: target-frame Gaussians -> world frame, and the shift to the snapshot time."""

from __future__ import annotations

import numpy as np

from service.inference.paths import world_paths


def _gaussians(rng: np.random.Generator, b: int = 4, m: int = 3, f: int = 5):
    mu = rng.normal(0.0, 20.0, size=(b, m, f, 2)).astype(np.float32)
    sigma = rng.uniform(0.1, 3.0, size=(b, m, f, 2)).astype(np.float32)
    rho = rng.uniform(-0.9, 0.9, size=(b, m, f)).astype(np.float32)
    return mu, sigma, rho


def test_covariances_rotate_as_r_sigma_r_transposed() -> None:
    rng = np.random.default_rng(0)
    mu, sigma, rho = _gaussians(rng)
    heading = rng.uniform(-np.pi, np.pi, size=4)
    origin = rng.normal(0.0, 100.0, size=(4, 2))
    out = world_paths(mu, sigma, rho, origin, heading, 0.0, 0.2)
    sx, sy, r = sigma[..., 0].astype(float), sigma[..., 1].astype(float), rho.astype(float)
    cov = np.stack([np.stack([sx * sx, r * sx * sy], -1), np.stack([r * sx * sy, sy * sy], -1)], -2)
    c, s = np.cos(heading), np.sin(heading)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)[:, None, None]
    world = rot @ cov @ np.swapaxes(rot, -1, -2)
    np.testing.assert_allclose(out.sigma_x_m, np.sqrt(world[..., 0, 0]), rtol=1e-12)
    np.testing.assert_allclose(out.sigma_y_m, np.sqrt(world[..., 1, 1]), rtol=1e-12)
    expected_rho = world[..., 0, 1] / np.sqrt(world[..., 0, 0] * world[..., 1, 1])
    np.testing.assert_allclose(out.rho, expected_rho, rtol=1e-9, atol=1e-12)
    xy = np.einsum("bij,bmfj->bmfi", rot[:, 0, 0], mu.astype(float)) + origin[:, None, None]
    np.testing.assert_allclose(out.xy_m, xy, rtol=1e-12, atol=1e-9)


def test_a_quarter_turn_swaps_the_axes_and_flips_the_correlation() -> None:
    mu, sigma, rho = _gaussians(np.random.default_rng(1), b=1)
    out = world_paths(mu, sigma, rho, np.zeros((1, 2)), np.array([np.pi / 2]), 0.0, 0.2)
    np.testing.assert_allclose(out.sigma_x_m, sigma[..., 1], rtol=1e-6)
    np.testing.assert_allclose(out.sigma_y_m, sigma[..., 0], rtol=1e-6)
    np.testing.assert_allclose(out.rho, -rho, atol=1e-6)
    np.testing.assert_allclose(out.xy_m[..., 0], -mu[..., 1], atol=1e-5)


def test_an_offset_between_ticks_interpolates_between_steps() -> None:
    mu, sigma, rho = _gaussians(np.random.default_rng(2), b=2)
    zero = np.zeros(2)
    on_grid = world_paths(mu, sigma, rho, np.zeros((2, 2)), zero, 0.0, 0.2)
    half = world_paths(mu, sigma, rho, np.zeros((2, 2)), zero, 0.1, 0.2)
    midway = 0.5 * (mu[:, :, :-1] + mu[:, :, 1:])
    np.testing.assert_allclose(half.xy_m[:, :, :-1], midway, atol=1e-5)
    np.testing.assert_allclose(on_grid.xy_m, mu, atol=1e-5)
