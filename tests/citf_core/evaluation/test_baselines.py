"""The cv baseline is exact on constant-velocity motion, through the real sampler."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.evaluation.run import evaluate_model, load_any_model
from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig, grid_recording, make_samples
from citf_core.sampling.shards import sample_arrays, tensors_from_arrays


def _constant_velocity_samples(accel: float = 0.0):
    t = np.arange(0, 20, 0.1)
    rows = []
    for v, (x0, speed, vy) in enumerate([(0.0, 20.0, 0.5), (60.0, 15.0, -0.3), (-50.0, 25.0, 0.0)]):
        x = x0 + speed * t + 0.5 * accel * t**2
        kin = np.stack(
            [
                x,
                3.5 * v + vy * t,
                speed + accel * t,
                np.full_like(t, vy),
                np.full_like(t, accel),
                0 * t,
            ],
            1,
        )
        rows.append((np.full(t.size, v), t, kin))
    ids, ts, kins = (np.concatenate(a) for a in zip(*rows, strict=True))
    rec = grid_recording("cv", ts, ids, kins, np.zeros(ts.size), np.full(ts.size, np.nan), 0.2)
    sets = make_samples(rec, SamplerConfig(), FeatureConfig(), stride=5)
    return tensors_from_arrays([sample_arrays(s) for s in sets])


def test_cv_has_zero_error_on_constant_velocity() -> None:
    result = evaluate_model(load_any_model("cv"), _constant_velocity_samples())
    assert result["samples"] > 10
    assert result["ade_m"] == pytest.approx(0.0, abs=1e-3)
    assert result["rmse_m"]["5"] == pytest.approx(0.0, abs=1e-3)


def test_ca_has_zero_error_on_constant_acceleration_and_cv_does_not() -> None:
    samples = _constant_velocity_samples(accel=0.5)
    assert evaluate_model(load_any_model("ca"), samples)["rmse_m"]["5"] == pytest.approx(
        0.0, abs=2e-3
    )
    assert evaluate_model(load_any_model("cv"), samples)["rmse_m"]["5"] > 1.0
