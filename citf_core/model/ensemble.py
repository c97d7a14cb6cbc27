"""An equal-weight ensemble of trained models of one input form, combined mode by mode.

Mode m of the ensemble is the equal mixture of the members' modes m, collapsed to one
bivariate Gaussian with the mixture's mean and covariance (moment matching): its mean is
the members' mean, its covariance their mean covariance plus the spread of their means,
so members that disagree widen the ellipse. Mode and maneuver probabilities are the
members' means. Members must have the same modes (maneuver-conditioned modes line up).

Shapes as :class:`~citf_core.model.prediction.PredictionTensors`: B targets, M modes, F
future steps.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from citf_core.model.inputs import wants_scene
from citf_core.model.prediction import PredictionTensors

# |rho| of the combined Gaussian stays below 1 (two members with exactly correlated
# errors would give 1, which no Gaussian has)
_RHO_LIMIT = 0.999


def combine(outputs: Sequence[PredictionTensors]) -> PredictionTensors:
    """The moment-matched equal mixture of the members' outputs, mode by mode."""
    mus = torch.stack([o.mu_m for o in outputs])  # (K, B, M, F, 2)
    mu = mus.mean(dim=0)
    spread = mus - mu  # deviations, not E[x^2] - mu^2: positions reach 150 m in float32
    sigmas = torch.stack([o.sigma_m for o in outputs])
    var = (sigmas.pow(2) + spread.pow(2)).mean(dim=0)
    rhos = torch.stack([o.rho for o in outputs])
    cov = (rhos * sigmas[..., 0] * sigmas[..., 1] + spread[..., 0] * spread[..., 1]).mean(dim=0)
    sigma = var.sqrt()
    rho = (cov / (sigma[..., 0] * sigma[..., 1])).clamp(-_RHO_LIMIT, _RHO_LIMIT)

    def mean(name: str) -> Tensor:
        return torch.stack([getattr(o, name) for o in outputs]).mean(dim=0)

    return PredictionTensors(
        mu, sigma, rho, mean("mode_prob"), mean("lateral_prob"), mean("longitudinal_prob")
    )


class Ensemble(nn.Module):
    """Members (eager or scripted) run on the same inputs; :func:`combine` of their outputs."""

    def __init__(self, members: Sequence[nn.Module]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members, got {len(members)}")
        forms = {wants_scene(m) for m in members}
        if len(forms) != 1:
            raise ValueError("ensemble members must read the same input form (scene or windows)")
        self.members = nn.ModuleList(members)
        self.input_form = "scene" if forms.pop() else "windows"

    def forward(self, *inputs: Tensor) -> PredictionTensors:
        outputs = [PredictionTensors(*m(*inputs)) for m in self.members]
        shapes = {tuple(o.mu_m.shape) for o in outputs}
        if len(shapes) != 1:
            raise ValueError(f"ensemble members predict different shapes: {sorted(shapes)}")
        return combine(outputs)
