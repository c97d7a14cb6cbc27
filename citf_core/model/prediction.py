"""The output contract shared by CITF, the baselines and the exported models.

Shapes: B targets, M modes (9 maneuver-conditioned modes, or 1), F future steps (25 at
5 Hz), positions in the target-centric frame of :class:`citf_core.batch.Batch`, metres.
Mode m = 3 * lateral + longitudinal, in the order of ``MODE_NAMES``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import Tensor

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS

MODE_NAMES = tuple(f"{lat}/{lon}" for lat in LATERAL_MANEUVERS for lon in LONGITUDINAL_MANEUVERS)
SINGLE_MODE_NAMES = ("single",)
_PROB_TOL = 1e-4


class PredictionTensors(NamedTuple):
    """What a model's ``forward`` returns (a NamedTuple, because TorchScript returns it)."""

    mu_m: Tensor
    sigma_m: Tensor
    rho: Tensor
    mode_prob: Tensor
    lateral_prob: Tensor
    longitudinal_prob: Tensor


@dataclass(frozen=True)
class Prediction:
    """A bivariate-Gaussian mixture over the target's future, per target.

    mu_m: (B, M, F, 2) mean position, metres, target frame.
    sigma_m: (B, M, F, 2) standard deviations along x and y, metres, > 0.
    rho: (B, M, F) correlation of x and y, |rho| < 1.
    mode_prob: (B, M) mixture weights, summing to 1.
    lateral_prob: (B, 3) over LATERAL_MANEUVERS; longitudinal_prob: (B, 3) over
        LONGITUDINAL_MANEUVERS. A model that does not predict maneuvers (single-mode CITF
        Model E, physics baselines) returns uniform 1/3 here.
    """

    mu_m: Tensor
    sigma_m: Tensor
    rho: Tensor
    mode_prob: Tensor
    lateral_prob: Tensor
    longitudinal_prob: Tensor

    def __post_init__(self) -> None:
        if self.mu_m.dim() != 4 or self.mu_m.shape[-1] != 2:
            raise ValueError(f"mu_m must be (B, M, F, 2), got {tuple(self.mu_m.shape)}")
        b, m, f, _ = self.mu_m.shape
        expected = {
            "sigma_m": (b, m, f, 2),
            "rho": (b, m, f),
            "mode_prob": (b, m),
            "lateral_prob": (b, len(LATERAL_MANEUVERS)),
            "longitudinal_prob": (b, len(LONGITUDINAL_MANEUVERS)),
        }
        for name, shape in expected.items():
            got = tuple(getattr(self, name).shape)
            if got != shape:
                raise ValueError(f"{name} must have shape {shape}, got {got}")

    @classmethod
    def from_tensors(cls, out: PredictionTensors) -> Prediction:
        """Wrap a model's raw output, checking shapes."""
        return cls(*out)

    @property
    def n_modes(self) -> int:
        """M."""
        return int(self.mu_m.shape[1])

    @property
    def mode_names(self) -> tuple[str, ...]:
        """Names of the M modes."""
        return MODE_NAMES if self.n_modes == len(MODE_NAMES) else SINGLE_MODE_NAMES

    def validity_errors(self) -> list[str]:
        """Violated output invariants (empty when sigma > 0, |rho| < 1, probs sum to 1)."""
        errors = []
        if not bool((self.sigma_m > 0).all()):
            errors.append("sigma_m must be positive")
        if not bool((self.rho.abs() < 1).all()):
            errors.append("|rho| must be < 1")
        for name in ("mode_prob", "lateral_prob", "longitudinal_prob"):
            total = getattr(self, name).sum(dim=-1)
            if not torch.allclose(total, torch.ones_like(total), atol=_PROB_TOL):
                errors.append(f"{name} must sum to 1")
        return errors

    def most_likely_xy_m(self) -> Tensor:
        """(B, F, 2) the mean trajectory of the most probable mode."""
        best = self.mode_prob.argmax(dim=1)
        return self.mu_m[torch.arange(self.mu_m.shape[0]), best]
