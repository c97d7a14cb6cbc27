"""Physics baselines: constant velocity, constant acceleration and lane following (IDM);
none has learned parameters.

Shapes: B targets, N agent slots (0 = target), H history steps, F future steps; M = 1.
"""

# No `from __future__ import annotations`: TorchScript reads the buffer annotation below.
import torch
from torch import Tensor, nn

from citf_core.model.config import IDMConfig, PhysicsConfig
from citf_core.model.inputs import check_inputs
from citf_core.model.layers import uniform_maneuvers
from citf_core.model.prediction import PredictionTensors


def single_mode(xy_m: Tensor, sigma_m: Tensor) -> PredictionTensors:
    """One certain mode: xy_m (B, F, 2) with the same spread sigma_m (F,) on both axes,
    no correlation and uniform maneuver probabilities."""
    b, f = xy_m.shape[0], xy_m.shape[1]
    sigma = sigma_m[None, None, :, None].expand(b, 1, f, 2)
    rho = torch.zeros(b, 1, f, dtype=xy_m.dtype, device=xy_m.device)
    lat, lon = uniform_maneuvers(b, xy_m)
    modes = torch.ones(b, 1, dtype=xy_m.dtype, device=xy_m.device)
    return PredictionTensors(xy_m[:, None], sigma.contiguous(), rho, modes, lat, lon)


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
        return single_mode(xy, self.sigma0_m + self.sigma_growth_mps * self.t_s)


class ConstantVelocity(_Extrapolation):
    """mu(t) = p + v t from the target's current position and velocity."""

    def __init__(self, config: PhysicsConfig | None = None) -> None:
        super().__init__(config or PhysicsConfig(), use_acceleration=False)


class ConstantAcceleration(_Extrapolation):
    """mu(t) = p + v t + a t^2 / 2 from the target's current kinematics."""

    def __init__(self, config: PhysicsConfig | None = None) -> None:
        super().__init__(config or PhysicsConfig(), use_acceleration=True)


class LaneFollowingIDM(nn.Module):
    """The target follows the nearest vehicle ahead in its lane by the IDM; with no such
    vehicle it drives towards the highest speed of its own history. Longitudinal motion is
    along the target frame's x axis (its heading); its lateral velocity decays with
    ``lateral_decay_s`` (a lane change in progress completes, a drift stops). The leader
    keeps its current velocity.
    """

    def __init__(self, config: IDMConfig | None = None) -> None:
        super().__init__()
        self.config = config or IDMConfig()
        self.history_steps = self.config.history_steps

    def _leader(
        self, kinematics: Tensor, agent_mask: Tensor, history_mask: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """(B,) x_m and vx_mps of the nearest neighbour ahead in the lane, and whether one
        exists."""
        now = kinematics[:, :, -1]  # (B, N, 6)
        x, y = now[..., 0], now[..., 1]
        present = agent_mask & history_mask[:, :, -1]
        present[:, 0] = False
        ahead = present & (x > 0) & ((y - y[:, :1]).abs() < self.config.lane_half_width_m)
        distance = torch.where(ahead, x, torch.full_like(x, float("inf")))
        nearest = distance.argmin(dim=1, keepdim=True)  # (B, 1)
        found = ahead.gather(1, nearest)[:, 0]
        return x.gather(1, nearest)[:, 0], now[..., 2].gather(1, nearest)[:, 0], found

    def forward(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        agent_mask: Tensor,
        history_mask: Tensor,
    ) -> PredictionTensors:
        check_inputs(kinematics, safety, behaviour, self.history_steps)
        c = self.config
        target = kinematics[:, 0]  # (B, H, 6)
        v = target[:, -1, 2].clamp(min=0.0)
        speeds = torch.linalg.vector_norm(target[..., 2:4], dim=-1)
        speeds = torch.where(history_mask[:, 0], speeds, torch.zeros_like(speeds))
        v0 = torch.maximum(speeds.max(dim=1).values * c.free_speed_factor, v)
        lead = self._leader(kinematics, agent_mask, history_mask)
        t_s = torch.arange(1, c.future_steps + 1, dtype=v.dtype, device=v.device) * c.dt_s
        decay = c.lateral_decay_s * (1.0 - torch.exp(-t_s / c.lateral_decay_s))
        lateral = target[:, -1, 1:2] + target[:, -1, 3:4] * decay
        xy = torch.stack([self._longitudinal_m(v, v0, lead), lateral], dim=-1)
        return single_mode(xy, c.sigma0_m + c.sigma_growth_mps * t_s)

    def _longitudinal_m(self, v: Tensor, v0: Tensor, lead: tuple[Tensor, Tensor, Tensor]) -> Tensor:
        """(B, F) distance travelled along x: IDM integrated with ``substeps`` per step;
        v, v0: (B,) current and desired speed; lead: as :meth:`_leader` returns."""
        c = self.config
        lead_x, lead_v, has_lead = lead[0], lead[1].clamp(min=0.0), lead[2]
        root_ab = (c.max_accel_mps2 * c.comfort_decel_mps2) ** 0.5
        h = c.dt_s / c.substeps
        x = torch.zeros_like(v)
        xs = []
        for step in range(c.future_steps * c.substeps):
            gap = (lead_x + lead_v * (step * h) - x - c.vehicle_length_m).clamp(min=0.1)
            s_star = c.min_gap_m + (v * c.time_headway_s + v * (v - lead_v) / (2 * root_ab)).clamp(
                min=0.0
            )
            interaction = torch.where(has_lead, (s_star / gap) ** 2, torch.zeros_like(v))
            # v0 = 0 (stood still all history): no urge to move, only the leader's term
            free = torch.where(v0 > 0, 1.0 - (v / v0.clamp(min=1e-6)) ** 4, torch.zeros_like(v))
            a = (c.max_accel_mps2 * (free - interaction)).clamp(min=-c.max_decel_mps2)
            v_next = (v + a * h).clamp(min=0.0)
            x = x + 0.5 * (v + v_next) * h
            v = v_next
            if (step + 1) % c.substeps == 0:
                xs.append(x)
        return torch.stack(xs, dim=1)
