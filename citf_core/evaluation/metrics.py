"""Trajectory-prediction metrics, each a small pure function over tensors (metres).

Shapes: B targets, M modes, F future steps. Only observed future points count
(``future_mask``). The "predicted" trajectory is always the most probable mode by the
model's own mode probabilities: never a mode chosen with the ground-truth maneuver.
"""

from __future__ import annotations

import torch
from torch import Tensor

from citf_core.model.losses import target_mixture_nll
from citf_core.model.prediction import Prediction

HORIZONS_S = (1, 2, 3, 4, 5)


def displacement_m(pred_xy_m: Tensor, true_xy_m: Tensor) -> Tensor:
    """(..., F, 2) pairs -> (..., F) Euclidean errors."""
    return torch.linalg.vector_norm(pred_xy_m - true_xy_m, dim=-1)


def ade_fde(err_m: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Per-target (B,) average error over observed points and error at the last one."""
    m = mask.to(err_m.dtype)
    count = m.sum(dim=-1).clamp(min=1)
    ade = (err_m * m).sum(dim=-1) / count
    last = (mask.cumsum(dim=-1) == mask.sum(dim=-1, keepdim=True)) & mask
    fde = (err_m * last.to(err_m.dtype)).sum(dim=-1)
    return ade, fde


def min_over_modes(pred: Prediction, true_xy_m: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Per-target (B,) minADE and minFDE over all M modes."""
    err = displacement_m(pred.mu_m, true_xy_m[:, None])  # (B, M, F)
    ade, fde = ade_fde(err, mask[:, None].expand_as(err))
    return ade.min(dim=1).values, fde.min(dim=1).values


def mixture_nll_per_point(pred: Prediction, true_xy_m: Tensor, mask: Tensor) -> Tensor:
    """(B,) -log p(future) of the mixture, divided by the observed points (nats/point)."""
    nll = target_mixture_nll(pred, true_xy_m, mask)
    return nll / mask.sum(dim=-1).clamp(min=1).to(nll.dtype)


def min_fde_mode(pred: Prediction, true_xy_m: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Per-target (B,) minFDE over the M modes and (B,) the index of the mode that has it
    (the first of equals), at each target's last observed point."""
    err = displacement_m(pred.mu_m, true_xy_m[:, None])  # (B, M, F)
    _, fde = ade_fde(err, mask[:, None].expand_as(err))
    best = fde.min(dim=1)
    return best.values, best.indices


def missed(min_fde_m: Tensor, threshold_m: float = 2.0) -> Tensor:
    """(B,) 1.0 where no mode ends within ``threshold_m`` of the truth (Argoverse's miss:
    minFDE > 2 m); the mean over targets is the miss rate MR."""
    return (min_fde_m > threshold_m).to(min_fde_m.dtype)


def brier_min_fde_m(min_fde_m: Tensor, best_prob: Tensor) -> Tensor:
    """(B,) Argoverse 2's brier-minFDE: minFDE plus (1 - p)^2, p the probability the model
    gave the mode with the minFDE (a right mode given little probability costs)."""
    return min_fde_m + (1.0 - best_prob) ** 2


def mahalanobis(mu_m: Tensor, sigma_m: Tensor, rho: Tensor, xy_m: Tensor) -> Tensor:
    """(..., F) Mahalanobis distance of xy (..., F, 2) from the bivariate Gaussians with
    means mu (..., F, 2), sigmas (..., F, 2) and correlations rho (..., F)."""
    z = (xy_m - mu_m) / sigma_m
    quad = (z[..., 0] ** 2 + z[..., 1] ** 2 - 2.0 * rho * z[..., 0] * z[..., 1]) / (1 - rho**2)
    return quad.clamp(min=0.0).sqrt()


def inside_ellipses(
    pred: Prediction, true_xy_m: Tensor, mask: Tensor, radii: tuple[float, ...] = (1.0, 2.0)
) -> Tensor:
    """(B, len(radii)) per target: its observed future points inside the k-sigma ellipse of
    the most probable mode, for each k of ``radii``. A calibrated 2-D Gaussian holds
    1 - exp(-k^2 / 2) of them: 39.3 % at 1 sigma, 86.5 % at 2 sigma."""
    best = pred.mode_prob.argmax(dim=1)
    rows = torch.arange(best.shape[0])
    d = mahalanobis(
        pred.mu_m[rows, best], pred.sigma_m[rows, best], pred.rho[rows, best], true_xy_m
    )
    return torch.stack([((d <= k) & mask).sum(dim=1) for k in radii], dim=1)
