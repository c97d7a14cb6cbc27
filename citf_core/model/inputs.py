"""Checks and masking of raw model inputs, shared by CITF and the baselines.

Every model's ``forward`` takes the raw tensors of :class:`citf_core.batch.Batch` (B
targets, N agent slots with 0 = target, H history steps) so the TorchScript export has a
plain tensor signature; :func:`predict` is the typed entry point from a ``Batch``.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.batch import N_BEHAVIOUR, N_KINEMATICS, N_SAFETY, Batch
from citf_core.model.prediction import Prediction

CHANNEL_WIDTHS = (N_KINEMATICS, N_SAFETY, N_BEHAVIOUR)  # what check_inputs hard-codes


def check_inputs(kinematics: Tensor, safety: Tensor, behaviour: Tensor, history_steps: int) -> None:
    """Raise ValueError unless the inputs are (B, N, history_steps, 6 / 5 / 18).

    Literal widths: TorchScript cannot read module globals such as ``N_KINEMATICS``
    (the ``CHANNEL_WIDTHS`` test keeps them equal to ``citf_core.batch``).
    """
    if kinematics.dim() != 4 or kinematics.shape[-1] != 6:
        raise ValueError("kinematics must be (B, N, H, 6)")
    if kinematics.shape[2] != history_steps:
        raise ValueError(
            "model expects "
            + str(history_steps)
            + " history steps, got "
            + str(kinematics.shape[2])
        )
    if kinematics.shape[1] < 1:
        raise ValueError("need at least one agent slot (the target)")
    if safety.shape[-1] != 5 or behaviour.shape[-1] != 18:
        raise ValueError("safety must be (B, N, H, 5) and behaviour (B, N, H, 18)")


def step_validity(agent_mask: Tensor, history_mask: Tensor) -> Tensor:
    """(B, N), (B, N, H) bool -> (B, N, H) bool: a real agent observed at that step."""
    return history_mask & agent_mask[:, :, None]


def zero_invalid(x: Tensor, valid: Tensor) -> Tensor:
    """(B, N, H, C) with (B, N, H) bool -> the same, zero where invalid.

    torch.where rather than a product: padded slots may hold NaN or inf, and 0 * inf = NaN.
    """
    return torch.where(valid[..., None], x, torch.zeros_like(x))


def predict(model: nn.Module, batch: Batch) -> Prediction:
    """Run any model of this package (eager or scripted) on a Batch -> Prediction."""
    if batch.size == 0:
        # the recurrent kernels reject empty batches with an opaque TorchScript error
        raise ValueError("batch has no targets (B = 0): nothing to predict")
    out = model(
        batch.kinematics, batch.safety, batch.behaviour, batch.agent_mask, batch.history_mask
    )
    return Prediction.from_tensors(out)
