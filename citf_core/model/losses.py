"""Negative log-likelihood of the bivariate-Gaussian mixture output (no model imports).

Shapes: B targets, M modes, F future steps; positions in metres.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from citf_core.model.prediction import Prediction


def bivariate_nll(mu_m: Tensor, sigma_m: Tensor, rho: Tensor, xy_m: Tensor) -> Tensor:
    """-log N(xy | mu, sigma, rho) per point: mu/sigma/xy (..., 2), rho (...) -> (...)."""
    z = (xy_m - mu_m) / sigma_m
    one_minus = 1.0 - rho * rho
    quad = (z[..., 0] ** 2 + z[..., 1] ** 2 - 2.0 * rho * z[..., 0] * z[..., 1]) / one_minus
    log_det = torch.log(sigma_m[..., 0]) + torch.log(sigma_m[..., 1]) + 0.5 * torch.log(one_minus)
    return 0.5 * quad + log_det + math.log(2.0 * math.pi)


def target_mixture_nll(prediction: Prediction, future_xy_m: Tensor, future_mask: Tensor) -> Tensor:
    """(B,) -log sum_m p_m prod_t N(y_t | mode m) over each target's observed steps.

    future_xy_m (B, F, 2), future_mask (B, F) bool.
    """
    per_point = bivariate_nll(
        prediction.mu_m, prediction.sigma_m, prediction.rho, future_xy_m[:, None]
    )
    per_mode = (per_point * future_mask[:, None].to(per_point.dtype)).sum(dim=-1)  # (B, M)
    return -torch.logsumexp(torch.log(prediction.mode_prob.clamp(min=1e-12)) - per_mode, dim=1)


def mixture_nll(prediction: Prediction, future_xy_m: Tensor, future_mask: Tensor) -> Tensor:
    """Mean over targets of :func:`target_mixture_nll`: a scalar."""
    return target_mixture_nll(prediction, future_xy_m, future_mask).mean()
