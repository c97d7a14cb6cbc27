"""The grid resampler: offline (whole track) and online (pair by pair) agree bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.sampling.grid import _interpolate, grid_range, resample


def _track(seed: int, hz: float, jitter: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = 12.3 + np.arange(60) / hz + rng.uniform(-jitter, jitter, 60) / hz
    return t, rng.normal(size=(60, 3)).cumsum(axis=0)


@pytest.mark.parametrize("hz,jitter", [(10.0, 0.0), (25.0, 0.0), (10.0, 0.3), (7.0, 0.45)])
def test_streaming_equals_offline(hz: float, jitter: float) -> None:
    t, v = _track(int(hz * 10), hz, jitter)
    k_all, v_all = resample(t, v, 0.2)
    ks, vs, last = [], [], None
    for i in range(t.size):
        lo = max(i - 1, 0)
        k, vals = resample(t[lo : i + 1], v[lo : i + 1], 0.2, k_after=last)
        if k.size:
            ks.append(k)
            vs.append(vals)
            last = int(k[-1])
    np.testing.assert_array_equal(np.concatenate(ks), k_all)
    np.testing.assert_array_equal(np.concatenate(vs), v_all)


def test_linear_values_and_end_points_survive_rounding() -> None:
    t = np.arange(0, 31) * 0.1  # 0.1 is not exact in binary
    v = np.stack([2.0 * t, -t], axis=1)
    k, vals = resample(t, v, 0.2)
    np.testing.assert_array_equal(k, np.arange(16))
    np.testing.assert_allclose(vals[:, 0], 2.0 * k * 0.2, atol=1e-12)
    assert grid_range(0.30000000000000004, 0.6, 0.2) == (2, 3)


def test_single_observation_on_and_off_the_grid() -> None:
    k, vals = resample(np.array([0.4]), np.array([[1.0, 2.0]]), 0.2)
    assert k.tolist() == [2] and vals.tolist() == [[1.0, 2.0]]
    k, _ = resample(np.array([0.5]), np.array([[1.0, 2.0]]), 0.2)
    assert k.size == 0


@pytest.mark.parametrize("seed", range(40))
def test_the_two_sample_path_equals_the_general_one(seed: int) -> None:
    rng = np.random.default_rng(seed)
    dt = 0.2
    t0 = float(rng.uniform(-50.0, 500.0))
    if seed % 4 == 0:  # start on a grid point (within rounding)
        t0 = round(t0 / dt) * dt
    span = float(rng.choice([0.04, 0.1, 0.2, 0.4, 1.3]))
    t1 = t0 + span
    if seed % 4 == 1:  # end on a grid point
        t1 = round(t1 / dt) * dt + (dt if round(t1 / dt) * dt <= t0 else 0.0)
    t, v = np.array([t0, t1]), rng.normal(size=(2, 7)) * 30.0
    k_after = None if seed % 3 else int(np.floor(t0 / dt))
    k, vals = resample(t, v, dt, k_after)
    np.testing.assert_array_equal(vals, _interpolate(t, v, k, dt))  # the many-sample path
