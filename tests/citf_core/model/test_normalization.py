"""Input transforms, fitted statistics, and the buffers that carry them into the export."""

from __future__ import annotations

import math

import pytest
import torch

from citf_core.model import Normalization, fit_normalization
from citf_core.model.normalization import InputNormalizer, transform_behaviour, transform_safety


def test_safety_transform_values() -> None:
    raw = torch.tensor([[5.0, 1.2, 2.0, 0.5, 0.0]])
    out = transform_safety(raw, ttc_max_s=10.0)
    expected = torch.tensor([[0.5, 1.2, 2.0, math.log(0.5), math.log(1e-3)]])
    assert torch.allclose(out, expected)


def test_behaviour_transform_is_log1p_and_guards_negatives() -> None:
    out = transform_behaviour(torch.tensor([0.0, math.e - 1.0, -1e-9]))
    assert torch.allclose(out, torch.tensor([0.0, 1.0, 0.0]))


def test_fitted_statistics_standardise_observed_steps() -> None:
    g = torch.Generator().manual_seed(0)
    kin = torch.randn(4, 3, 16, 6, generator=g) * 7.0 + 3.0
    safety = torch.rand(4, 3, 16, 5, generator=g) * 3.0
    behaviour = torch.rand(4, 3, 16, 18, generator=g) * 40.0
    valid = torch.rand(4, 3, 16, generator=g) > 0.2
    kin[~valid] = 1e6  # unobserved steps must not enter the statistics
    stats = fit_normalization(kin, safety, behaviour, valid, ttc_max_s=10.0)
    norm = InputNormalizer(stats)
    for x in (norm.kinematics(kin), norm.safety(safety), norm.behaviour(behaviour)):
        observed = x[valid]
        assert torch.allclose(observed.mean(dim=0), torch.zeros(x.shape[-1]), atol=1e-4)
        assert torch.allclose(observed.std(dim=0), torch.ones(x.shape[-1]), atol=1e-3)
    recovered = norm.stats().to_dict()  # float32 buffers: equal to float32 precision
    for key, value in stats.to_dict().items():
        assert recovered[key] == pytest.approx(value, rel=1e-5, abs=1e-6), key


def test_round_trip_through_dict_and_buffers() -> None:
    stats = Normalization(behaviour_std=(2.0,) * 18, ttc_max_s=8.0)
    assert Normalization.from_dict(stats.to_dict()) == stats
    assert InputNormalizer(stats).stats() == stats
    assert "behaviour_std" in dict(InputNormalizer(stats).named_buffers())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"safety_mean": (0.0,) * 4}, "needs 5"),
        ({"kinematics_std": (1.0, 1.0, 1.0, 1.0, 1.0, 0.0)}, "positive"),
        ({"behaviour_mean": (float("nan"),) * 18}, "finite"),
    ],
)
def test_bad_statistics_are_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Normalization(**kwargs)


def test_too_little_data_is_refused() -> None:
    x = torch.zeros(1, 1, 2, 6)
    with pytest.raises(ValueError, match="at least two"):
        fit_normalization(
            x, x[..., :5], torch.zeros(1, 1, 2, 18), torch.tensor([[[True, False]]]), 10.0
        )


def test_priority_scales_bring_differences_and_offsets_to_unit_rms() -> None:
    from citf_core.model.priority import priority_inputs

    g = torch.Generator().manual_seed(1)
    kin = torch.randn(8, 4, 16, 6, generator=g).cumsum(dim=2) * 0.3 + 20.0
    valid = torch.rand(8, 4, 16, generator=g) > 0.1
    stats = fit_normalization(
        kin, kin[..., :5], kin[..., :1].repeat(1, 1, 1, 18).abs(), valid, 10.0
    )
    assert len(stats.priority_scale) == 18
    norm = InputNormalizer(stats)
    for relative in (True, False):
        pooled = norm.priority(priority_inputs(kin, valid, relative), relative)
        s_ok = valid[:, :, 1:] & valid[:, :, :-1]
        s = pooled[:, :, 1:, :6][s_ok]
        assert torch.allclose(s.pow(2).mean(dim=0).sqrt(), torch.ones(6), atol=1e-3)
        p_ok = (valid & valid[:, :1])[:, 1:] if relative else valid
        p = (pooled[:, 1:, :, 6:] if relative else pooled[..., 6:])[p_ok]
        assert torch.allclose(p.pow(2).mean(dim=0).sqrt(), torch.ones(6), atol=1e-3)


def test_priority_scales_are_18_positive_values_and_round_trip() -> None:
    identity = Normalization()
    assert identity.priority_scale == (1.0,) * 18
    assert InputNormalizer(identity).stats() == identity
    with pytest.raises(ValueError, match="priority_scale needs 18"):
        Normalization(priority_scale=())
    with pytest.raises(ValueError, match="priority_scale needs 18"):
        Normalization(priority_scale=(1.0,) * 12)
    with pytest.raises(ValueError, match="positive"):
        Normalization(priority_scale=(0.0,) * 18)


def test_priority_scales_without_any_neighbour_are_one() -> None:
    from citf_core.model.normalization import priority_scales

    kin = torch.randn(3, 1, 16, 6)  # target only
    scales = priority_scales(kin, torch.ones(3, 1, 16, dtype=torch.bool))
    assert scales[6:12] == (1.0,) * 6 and all(v > 0 for v in scales)
