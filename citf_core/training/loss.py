"""The multi-task training loss: RMSE and NLL weighted by learned uncertainty, plus CE.

Following Kendall et al. (2018), each regression task i gets a learned log-variance s_i
and contributes exp(-s_i) * L_i + s_i. The NLL of a Gaussian is negative once the
predicted sigmas are small, and then that form drives s_i down without bound: the NLL's
weight exp(-s_i) grows until it drowns the maneuver cross-entropy (seen: weight 20, and a
most-likely mode worse than constant velocity). The s_i are therefore kept in
(0, limit) (TrainConfig.log_var_limit) through a sigmoid: a task's weight can fall, never
exceed 1. Regression terms use the mode of the ground-truth maneuver
(teacher forcing, as CS-LSTM trains; evaluation never does this). Cross-entropy on the
lateral and longitudinal maneuver probabilities trains the mode weights, with a fixed
weight (TrainConfig.maneuver_weight, 1 by default). A model with its own mode head
(CITFConfig.mode_head) also gets, with that weight, the cross-entropy of its mode
probabilities against the mode whose path is nearest the future (least squared error
over the observed points), the target taken without gradient.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.batch import LONGITUDINAL_MANEUVERS, Batch
from citf_core.model.losses import bivariate_nll
from citf_core.model.prediction import Prediction
from citf_core.scene import SceneBatch


def true_mode(pred: Prediction, batch: Batch | SceneBatch) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """mu (B, F, 2), sigma (B, F, 2), rho (B, F) of the ground-truth maneuver's mode."""
    if pred.n_modes == 1:
        index = torch.zeros(pred.mu_m.shape[0], dtype=torch.long, device=pred.mu_m.device)
    else:
        assert batch.lateral is not None and batch.longitudinal is not None
        index = batch.lateral * len(LONGITUDINAL_MANEUVERS) + batch.longitudinal
    rows = torch.arange(index.shape[0], device=index.device)
    return pred.mu_m[rows, index], pred.sigma_m[rows, index], pred.rho[rows, index], index


def nearest_mode(pred: Prediction, batch: Batch | SceneBatch) -> Tensor:
    """(B,) the mode whose mean path has the least squared error over each target's
    observed future points (no gradient)."""
    assert batch.future_xy_m is not None and batch.future_mask is not None
    with torch.no_grad():
        sq = (pred.mu_m - batch.future_xy_m[:, None]).pow(2).sum(dim=-1)  # (B, M, F)
        return (sq * batch.future_mask[:, None].to(sq.dtype)).sum(dim=-1).argmin(dim=1)


def masked_mean(values: Tensor, mask: Tensor) -> Tensor:
    """Mean of values (B, F) over mask (B, F) True entries (0 if none)."""
    m = mask.to(values.dtype)
    return (values * m).sum() / m.sum().clamp(min=1.0)


class MultiTaskLoss(nn.Module):
    """Learned-uncertainty weighting of RMSE and NLL, plus maneuver cross-entropy."""

    def __init__(
        self, log_var_limit: float = 3.0, maneuver_weight: float = 1.0, mode_head: bool = False
    ) -> None:
        super().__init__()
        self.maneuver_weight = maneuver_weight
        self.mode_head = mode_head
        # Unconstrained; s = limit * sigmoid(.) starts near 0 (weights near 1).
        self.log_var = nn.Parameter(torch.full((2,), -4.0))
        self.limit = log_var_limit

    def forward(
        self, pred: Prediction, batch: Batch | SceneBatch, mse_only: bool = False
    ) -> tuple[Tensor, dict[str, float]]:
        """Scalar loss and its parts (floats, for logging)."""
        assert batch.future_xy_m is not None and batch.future_mask is not None
        mu, sigma, rho, _ = true_mode(pred, batch)
        mask = batch.future_mask
        sq = (mu - batch.future_xy_m).pow(2).sum(dim=-1)
        mse = masked_mean(sq, mask)
        if mse_only:
            # Every output takes part (with weight 0), so DDP sees a gradient for every
            # parameter, the maneuver heads included, in pre-training too.
            unused = (
                pred.sigma_m.sum()
                + pred.rho.sum()
                + pred.lateral_prob.sum()
                + pred.longitudinal_prob.sum()
            )
            return mse + 0.0 * unused, {"mse": float(mse.detach())}
        rmse = mse.clamp(min=1e-12).sqrt()
        nll = masked_mean(bivariate_nll(mu, sigma, rho, batch.future_xy_m), mask)
        s = self.limit * torch.sigmoid(self.log_var)  # in (0, limit), smooth everywhere
        total = torch.exp(-s[0]) * rmse + s[0] + torch.exp(-s[1]) * nll + s[1]
        parts = {"rmse": float(rmse.detach()), "nll": float(nll.detach())}
        if pred.n_modes > 1:
            assert batch.lateral is not None and batch.longitudinal is not None
            rows = torch.arange(mask.shape[0], device=mask.device)
            ce = -(
                torch.log(pred.lateral_prob[rows, batch.lateral].clamp(min=1e-9))
                + torch.log(pred.longitudinal_prob[rows, batch.longitudinal].clamp(min=1e-9))
            ).mean()
            if self.mode_head:
                nearest = nearest_mode(pred, batch)
                ce_mode = -torch.log(pred.mode_prob[rows, nearest].clamp(min=1e-9)).mean()
                ce = ce + ce_mode
                parts["ce_mode"] = float(ce_mode.detach())
            total = total + self.maneuver_weight * ce
            parts["ce"] = float(ce.detach())
        return total, parts
