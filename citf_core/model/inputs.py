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
from citf_core.scene import SceneBatch

CHANNEL_WIDTHS = (N_KINEMATICS, N_SAFETY, N_BEHAVIOUR)  # what check_inputs hard-codes
# the Batch tensors a target-centric model's forward takes, in order
WINDOW_INPUT_FIELDS = ("kinematics", "safety", "behaviour", "agent_mask", "history_mask")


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


def check_scene_inputs(
    kinematics: Tensor,
    safety: Tensor,
    behaviour: Tensor,
    history_mask: Tensor,
    vehicle_heading_rad: Tensor,
    neighbors: Tensor,
    targets: Tensor,
    history_steps: int,
) -> None:
    """Raise ValueError unless the tensors are a SceneBatch's with ``history_steps`` steps,
    neighbour rows in [-1, V), target rows in [0, V), at least one target, and every
    target observed at the current step (literal widths: see :func:`check_inputs`)."""
    if kinematics.dim() != 3 or kinematics.shape[-1] != 6:
        raise ValueError("kinematics must be (V, H, 6)")
    v, h = kinematics.shape[0], kinematics.shape[1]
    if h != history_steps:
        raise ValueError("model expects " + str(history_steps) + " history steps, got " + str(h))
    if safety.shape != (v, h, 5) or behaviour.shape != (v, h, 18):
        raise ValueError("safety must be (V, H, 5) and behaviour (V, H, 18)")
    if history_mask.shape != (v, h) or vehicle_heading_rad.shape != (v,):
        raise ValueError("history_mask must be (V, H) and vehicle_heading_rad (V,)")
    if neighbors.dim() != 2 or neighbors.shape[0] != v:
        raise ValueError("neighbors must be (V, K)")
    if targets.dim() != 1 or targets.shape[0] == 0:
        raise ValueError("targets must be (B,) with B >= 1: nothing to predict")
    if neighbors.numel() > 0 and (int(neighbors.min()) < -1 or int(neighbors.max()) >= v):
        raise ValueError("neighbors holds a row outside [-1, V) (V = " + str(v) + ")")
    if int(targets.min()) < 0 or int(targets.max()) >= v:
        raise ValueError("targets holds a row outside [0, V) (V = " + str(v) + ")")
    if not bool(history_mask[targets, -1].all()):
        raise ValueError("a target is not observed at the current step")


def wants_scene(model: nn.Module) -> bool:
    """Whether ``model`` (eager or scripted) reads a SceneBatch rather than a Batch."""
    return getattr(model, "input_form", "windows") == "scene"


def predict(model: nn.Module, batch: Batch | SceneBatch) -> Prediction:
    """Run any model of this package (eager or scripted) on the input form it reads ->
    Prediction; ValueError for the other form."""
    if batch.size == 0:
        # the recurrent kernels reject empty batches with an opaque TorchScript error
        raise ValueError("batch has no targets (B = 0): nothing to predict")
    scene = wants_scene(model)
    if isinstance(batch, SceneBatch) != scene:
        want, got = ("a scene", "windows") if scene else ("windows", "a scene")
        raise ValueError(f"this model reads {want}, it was given {got}")
    if isinstance(batch, SceneBatch):
        out = model(
            batch.kinematics,
            batch.safety,
            batch.behaviour,
            batch.history_mask,
            batch.vehicle_heading_rad,
            batch.neighbors,
            batch.targets,
        )
    else:
        out = model(
            batch.kinematics, batch.safety, batch.behaviour, batch.agent_mask, batch.history_mask
        )
    return Prediction.from_tensors(out)
