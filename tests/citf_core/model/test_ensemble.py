"""An ensemble is the moment-matched equal mixture of its members, mode by mode."""

from __future__ import annotations

import pytest
import torch

from citf_core.model.ensemble import Ensemble, combine
from citf_core.model.inputs import predict
from citf_core.model.prediction import PredictionTensors
from citf_core.model.registry import build_model
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from tests.citf_core.model.test_scene_citf import TARGETS, highway


def _output(seed: int, b: int = 3, m: int = 9, f: int = 4) -> PredictionTensors:
    g = torch.Generator().manual_seed(seed)
    prob = torch.softmax(torch.randn(b, m, generator=g), dim=1)
    three = torch.softmax(torch.randn(b, 3, generator=g), dim=1)
    return PredictionTensors(
        torch.randn(b, m, f, 2, generator=g) * 5,
        torch.rand(b, m, f, 2, generator=g) + 0.1,
        torch.rand(b, m, f, generator=g) * 1.6 - 0.8,
        prob, three, three.flip(1),
    )  # fmt: skip


def test_one_model_twice_is_that_model() -> None:
    one = _output(0)
    both = combine([one, one])
    for got, want in zip(both, one, strict=True):
        torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)


def test_two_members_match_their_mixtures_moments() -> None:
    """Each mode's mean and covariance are those of the equal mixture of the members'
    Gaussians, sampled."""
    a, b = _output(1, b=1, m=1, f=1), _output(2, b=1, m=1, f=1)
    out = combine([a, b])
    samples = []
    for o in (a, b):
        sx, sy, r = o.sigma_m[0, 0, 0, 0], o.sigma_m[0, 0, 0, 1], o.rho[0, 0, 0]
        cov = torch.tensor([[sx**2, r * sx * sy], [r * sx * sy, sy**2]])
        normal = torch.distributions.MultivariateNormal(o.mu_m[0, 0, 0], cov)
        samples.append(normal.sample((200_000,)))
    xy = torch.cat(samples)
    torch.testing.assert_close(out.mu_m[0, 0, 0], xy.mean(0), atol=0.05, rtol=0)
    torch.testing.assert_close(out.sigma_m[0, 0, 0], xy.std(0), atol=0.05, rtol=0.01)
    rho = torch.corrcoef(xy.T)[0, 1]
    assert float(out.rho[0, 0, 0]) == pytest.approx(float(rho), abs=0.01)
    torch.testing.assert_close(out.mode_prob, (a.mode_prob + b.mode_prob) / 2)


def test_an_ensemble_of_scene_models_predicts_their_combination() -> None:
    torch.manual_seed(0)
    members = [build_model("citf-scene").eval() for _ in range(2)]
    ensemble = Ensemble(members).eval()
    batch = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    with torch.no_grad():
        got = predict(ensemble, batch)
        want = combine([PredictionTensors(*m(*_inputs(batch))) for m in members])
    torch.testing.assert_close(got.mu_m, want.mu_m)
    assert got.validity_errors() == []
    with pytest.raises(ValueError, match="at least two members"):
        Ensemble(members[:1])
    with pytest.raises(ValueError, match="same input form"):
        Ensemble([members[0], build_model("citf")])


def _inputs(batch: object) -> list[torch.Tensor]:
    names = ("kinematics", "safety", "behaviour", "history_mask", "vehicle_heading_rad",
             "neighbors", "targets")  # fmt: skip
    return [getattr(batch, n) for n in names]
