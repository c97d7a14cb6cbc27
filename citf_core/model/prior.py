"""The constant-velocity prior that CITF and the LSTM baseline predict a residual on.

Not in the paper. Futures reach ~150 m in 5 s, while the part a learned model can add to
"keep going as you are" is a few metres; predicting that residual lets a 2-core, one-hour
training budget go to interaction and maneuvers instead of relearning kinematics. It has
no parameters and uses only the target's current position and velocity, which both the
paper's model and the baselines see anyway.
"""

# No `from __future__ import annotations`: TorchScript reads the buffer annotation below.
import torch
from torch import Tensor, nn


class VelocityPrior(nn.Module):
    """(B, N, H, 6) raw kinematics -> (B, 1, F, 2) p + v t of the target, target frame."""

    t_s: torch.Tensor

    def __init__(self, future_steps: int, dt_s: float) -> None:
        super().__init__()
        t_s = torch.arange(1, future_steps + 1, dtype=torch.float32) * dt_s
        self.register_buffer("t_s", t_s)

    def forward(self, kinematics: Tensor) -> Tensor:
        now = kinematics[:, 0, -1]  # (B, 6): the target at the current step
        return (now[:, None, 0:2] + now[:, None, 2:4] * self.t_s[None, :, None])[:, None]
