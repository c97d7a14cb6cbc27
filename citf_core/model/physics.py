"""Physics baselines: constant velocity and constant acceleration (no parameters).

Shapes: B targets, N agent slots (0 = target), H history steps, F future steps; M = 1.
"""

# No `from __future__ import annotations`: TorchScript reads the buffer annotation below.
import torch
from torch import Tensor, nn

from citf_core.model.config import PhysicsConfig
from citf_core.model.inputs import check_inputs
from citf_core.model.layers import uniform_maneuvers
from citf_core.model.prediction import PredictionTensors


class _Extrapolation(nn.Module):
    """Extrapolate the target's current state; ``use_acceleration`` picks CV or CA."""

    t_s: torch.Tensor

    def __init__(self, config: PhysicsConfig, use_acceleration: bool) -> None:
        super().__init__()
        self.config = config
        self.history_steps = config.history_steps
        self.use_acceleration = use_acceleration
        self.sigma0_m = float(config.sigma0_m)
        self.sigma_growth_mps = float(config.sigma_growth_mps)
        t_s = torch.arange(1, config.future_steps + 1, dtype=torch.float32) * config.dt_s
        self.register_buffer("t_s", t_s)  # (F,) seconds after the current step

    def forward(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        agent_mask: Tensor,
        history_mask: Tensor,
    ) -> PredictionTensors:
        check_inputs(kinematics, safety, behaviour, self.history_steps)
        now = kinematics[:, 0, -1]  # (B, 6): the target at the current step
        t = self.t_s[None, :, None]  # (1, F, 1)
        xy = now[:, None, 0:2] + now[:, None, 2:4] * t
        if self.use_acceleration:
            xy = xy + 0.5 * now[:, None, 4:6] * t * t
        b, f = xy.shape[0], xy.shape[1]
        sigma = (self.sigma0_m + self.sigma_growth_mps * self.t_s)[None, None, :, None].expand(
            b, 1, f, 2
        )
        rho = torch.zeros(b, 1, f, dtype=xy.dtype, device=xy.device)
        lat, lon = uniform_maneuvers(b, xy)
        modes = torch.ones(b, 1, dtype=xy.dtype, device=xy.device)
        return PredictionTensors(xy[:, None], sigma.contiguous(), rho, modes, lat, lon)


class ConstantVelocity(_Extrapolation):
    """mu(t) = p + v t from the target's current position and velocity."""

    def __init__(self, config: PhysicsConfig | None = None) -> None:
        super().__init__(config or PhysicsConfig(), use_acceleration=False)


class ConstantAcceleration(_Extrapolation):
    """mu(t) = p + v t + a t^2 / 2 from the target's current kinematics."""

    def __init__(self, config: PhysicsConfig | None = None) -> None:
        super().__init__(config or PhysicsConfig(), use_acceleration=True)
