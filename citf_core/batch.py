"""The typed tensor contract between the sample maker, the models and the service.

Shapes use B = targets in the batch, N = agents per sample (index 0 is the target,
1..N-1 its neighbours, mask-padded), H = history steps (16 at 5 Hz = 3 s, the last one
being the current time), F = future steps (25 at 5 Hz = 5 s).

All positions are in the *target-centric frame* of each sample: origin at the target's
position at the current (last history) step, x axis along its heading, metres. The world
pose of that frame is kept in ``origin_xy_m`` and ``heading_rad`` so predictions can be
mapped back to the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import torch

N_SAFETY = 5
N_BEHAVIOUR = 18
N_KINEMATICS = 6  # x, y, vx, vy, ax, ay
LATERAL_MANEUVERS = ("keep", "left", "right")
LONGITUDINAL_MANEUVERS = ("constant", "brake", "accelerate")
# The fields a model reads (the rest of a Batch are training targets).
INPUT_FIELDS = (
    "kinematics",
    "safety",
    "behaviour",
    "agent_mask",
    "history_mask",
    "origin_xy_m",
    "heading_rad",
)


@dataclass(frozen=True)
class Batch:
    """Model inputs (and, for training and evaluation, targets) for B prediction targets.

    kinematics: (B, N, H, 6) float32, x_m, y_m, vx_mps, vy_mps, ax_mps2, ay_mps2 in the
        target frame.
    safety: (B, N, H, 5) float32, ttc, tet, tit, srp, drv (raw spec units; the model
        applies its own documented input transform).
    behaviour: (B, N, H, 18) float32, bmi/bti/bci x 6 centralities, spec order.
    agent_mask: (B, N) bool, True where the agent slot holds a real vehicle (slot 0 always).
    history_mask: (B, N, H) bool, True where the step was observed (or interpolated).
    origin_xy_m: (B, 2) float64-able float32, world position of the target frame origin.
    heading_rad: (B,) float32, world heading of the target frame x axis.
    future_xy_m: (B, F, 2) float32, ground-truth target future in the target frame
        (zeros where unobserved), or None at inference time.
    future_mask: (B, F) bool, True where the future point was observed, or None.
    lateral: (B,) int64 index into LATERAL_MANEUVERS, or None.
    longitudinal: (B,) int64 index into LONGITUDINAL_MANEUVERS, or None.
    """

    kinematics: torch.Tensor
    safety: torch.Tensor
    behaviour: torch.Tensor
    agent_mask: torch.Tensor
    history_mask: torch.Tensor
    origin_xy_m: torch.Tensor
    heading_rad: torch.Tensor
    future_xy_m: torch.Tensor | None = None
    future_mask: torch.Tensor | None = None
    lateral: torch.Tensor | None = None
    longitudinal: torch.Tensor | None = None

    def __post_init__(self) -> None:
        if self.kinematics.dim() != 4 or self.kinematics.shape[-1] != N_KINEMATICS:
            raise ValueError(f"kinematics must be (B, N, H, 6), got {tuple(self.kinematics.shape)}")
        b, n, h, _ = self.kinematics.shape
        expected = {
            "safety": (b, n, h, N_SAFETY),
            "behaviour": (b, n, h, N_BEHAVIOUR),
            "agent_mask": (b, n),
            "history_mask": (b, n, h),
            "origin_xy_m": (b, 2),
            "heading_rad": (b,),
        }
        check_shapes(self, expected)
        if self.future_xy_m is not None:
            if self.future_xy_m.dim() != 3 or self.future_xy_m.shape[0] != b:
                raise ValueError(
                    f"future_xy_m must be (B, F, 2), got {tuple(self.future_xy_m.shape)}"
                )
            f = self.future_xy_m.shape[1]
            for name, shape in (("future_mask", (b, f)), ("lateral", (b,)), ("longitudinal", (b,))):
                value = getattr(self, name)
                if value is not None and tuple(value.shape) != shape:
                    raise ValueError(f"{name} must have shape {shape}, got {tuple(value.shape)}")

    @property
    def size(self) -> int:
        """B, the number of targets."""
        return int(self.kinematics.shape[0])

    def to(self, device: torch.device | str) -> Batch:
        """The same batch with every tensor moved to ``device``."""
        return Batch(**tensors_moved(self, device))


def check_shapes(batch: Any, expected: dict[str, tuple[int, ...]]) -> None:
    """ValueError naming the first field of ``batch`` whose shape is not ``expected``."""
    for name, shape in expected.items():
        got = tuple(getattr(batch, name).shape)
        if got != shape:
            raise ValueError(f"{name} must have shape {shape}, got {got}")


def tensors_moved(batch: Any, device: torch.device | str) -> dict[str, Any]:
    """The fields of a batch dataclass, every tensor moved to ``device`` (None kept)."""
    return {
        f.name: (v.to(device) if isinstance(v, torch.Tensor) else v)
        for f in fields(batch)
        for v in [getattr(batch, f.name)]
    }
