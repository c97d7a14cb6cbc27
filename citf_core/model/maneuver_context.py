"""What the maneuver heads see of the target's neighbours (``maneuver_neighbors``).

Shapes: B targets, K neighbour slots, H history steps, d the embedding width.

The longitudinal maneuver is mostly the leader's gap and closing speed, which otherwise
reach the heads only through the fused tokens and the decoder's two LSTMs (docs/model.md;
not screened yet). With this option the heads read each neighbour's position, velocity and
acceleration relative to the target in the target's frame (eq. 29's P_ij, scaled as the
priority inputs), now and 1 s before, with whether each was observed: one MLP per
neighbour, then a maximum over the observed ones, so any K and any slot order give the
same answer (a target without neighbours reads zeros).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.batch import N_KINEMATICS
from citf_core.model.layers import mlp

CONTEXT_LAG_STEPS = 5  # the earlier of the two steps read: 1 s before now at 5 Hz


class NeighbourContext(nn.Module):
    """pair (B, K, H, 6) scaled, zero where undefined; defined (B, K, H) bool -> (B, d)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim
        self.lag_steps = CONTEXT_LAG_STEPS  # TorchScript reads no module globals
        self.embed = nn.Sequential(mlp(2 * (N_KINEMATICS + 1), dim), mlp(dim, dim))

    def forward(self, pair: Tensor, defined: Tensor) -> Tensor:
        b, k, h = defined.shape
        if k == 0:
            return torch.zeros(b, self.dim, dtype=pair.dtype, device=pair.device)
        now, before = h - 1, max(h - 1 - self.lag_steps, 0)
        ok = torch.stack([defined[:, :, before], defined[:, :, now]], dim=2)  # (B, K, 2)
        steps = torch.stack([pair[:, :, before], pair[:, :, now]], dim=2)  # (B, K, 2, 6)
        x = torch.cat([steps.reshape(b, k, -1), ok.to(pair.dtype)], dim=-1)
        seen = ok.any(dim=-1, keepdim=True).to(pair.dtype)  # (B, K, 1)
        return (self.embed(x) * seen).amax(dim=1)  # ReLU outputs: unseen slots give 0


def window_pairs(kinematics: Tensor, valid: Tensor) -> tuple[Tensor, Tensor]:
    """Target-frame window kinematics (B, N, H, 6) with slot 0 the target, valid (B, N, H)
    -> each neighbour minus the target (B, N - 1, H, 6), zero unless both are observed,
    and where both are (B, N - 1, H): the scene form's ``pair_kinematics`` of a window."""
    both = valid[:, 1:] & valid[:, :1]
    diff = kinematics[:, 1:] - kinematics[:, :1]
    return torch.where(both[..., None], diff, torch.zeros_like(diff)), both
