"""The bivariate-Gaussian NLL against torch.distributions, and the mixture NLL."""

from __future__ import annotations

import math

import torch

from citf_core.model import Prediction
from citf_core.model.losses import bivariate_nll, mixture_nll


def test_bivariate_nll_matches_torch_distributions() -> None:
    mu, sigma, rho = torch.tensor([1.0, -2.0]), torch.tensor([0.5, 2.0]), torch.tensor(0.6)
    xy = torch.tensor([1.3, -1.0])
    cov = torch.tensor([[0.25, 0.6 * 0.5 * 2.0], [0.6 * 0.5 * 2.0, 4.0]])
    expected = -torch.distributions.MultivariateNormal(mu, cov).log_prob(xy)
    assert torch.allclose(bivariate_nll(mu, sigma, rho, xy), expected, atol=1e-5)


def _prediction(mode_prob: list[float], mus: list[float]) -> Prediction:
    m = len(mode_prob)
    mu = torch.tensor(mus).reshape(1, m, 1, 1).expand(1, m, 2, 2).contiguous()
    return Prediction(
        mu,
        torch.ones(1, m, 2, 2),
        torch.zeros(1, m, 2),
        torch.tensor([mode_prob]),
        torch.full((1, 3), 1 / 3),
        torch.full((1, 3), 1 / 3),
    )


def test_mixture_nll_of_one_mode_is_the_sum_over_observed_steps() -> None:
    pred = _prediction([1.0], [0.0])
    future = torch.zeros(1, 2, 2)
    mask = torch.tensor([[True, False]])
    assert torch.allclose(mixture_nll(pred, future, mask), torch.tensor(math.log(2 * math.pi)))


def test_mixture_nll_prefers_the_mode_that_fits() -> None:
    future = torch.zeros(1, 2, 2)
    mask = torch.ones(1, 2, dtype=torch.bool)
    good = mixture_nll(_prediction([0.9, 0.1], [0.0, 5.0]), future, mask)
    bad = mixture_nll(_prediction([0.1, 0.9], [0.0, 5.0]), future, mask)
    assert good < bad
