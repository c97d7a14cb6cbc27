"""Priority-Aware Module (eqs. 28-31): pooled position vectors -> LSTM -> MHA -> GLU/MLP/LN.

Shapes: B targets, N agent slots (0 = target), H history steps.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.batch import N_KINEMATICS
from citf_core.model.config import CITFConfig
from citf_core.model.layers import GatedNorm, MultiHeadAttention


def priority_inputs(kinematics: Tensor, valid: Tensor, relative: bool) -> Tensor:
    """S_i (eq. 28) ‖ P_i0 (eq. 29): (B, N, H, 6) kinematics -> (B, N, H, 12), in the units
    of the input (CITF passes raw target-frame kinematics and scales the result by
    ``InputNormalizer.priority``; statistics from before that pass standardised ones).

    S_i: first differences of (p, v, a) per agent; zero at the first step and wherever the
    previous step is unobserved. P_i0: agent minus target (slot 0) at the same step, zero
    where either is unobserved; the paper's pairwise P_ij is taken against the target, the
    one agent being predicted (pairs among neighbours reach the model through the GCN).
    ``relative=False`` (ablation Model C) feeds the absolute target-frame (p, v, a) instead.
    """
    step_ok = valid[:, :, 1:] & valid[:, :, :-1]
    diff = (kinematics[:, :, 1:] - kinematics[:, :, :-1]) * step_ok[..., None].to(kinematics.dtype)
    s = torch.cat([torch.zeros_like(kinematics[:, :, :1]), diff], dim=2)
    if relative:
        pair_ok = valid & valid[:, :1]
        p = (kinematics - kinematics[:, :1]) * pair_ok[..., None].to(kinematics.dtype)
    else:
        p = kinematics * valid[..., None].to(kinematics.dtype)
    return torch.cat([s, p], dim=-1)


class PriorityEncoder(nn.Module):
    """(B, N, H, width) pooled position vectors -> (B, N, H, C_enc) priority features."""

    def __init__(self, config: CITFConfig, width: int | None = None) -> None:
        """width: the LSTM's input channels, by default [h_bar ‖] S ‖ P (12 or 18)."""
        super().__init__()
        if width is None:
            width = (3 if config.agent_history else 2) * N_KINEMATICS
        self.lstm = nn.LSTM(width, config.lstm_dim, batch_first=True)
        d = config.encoder_dim
        self.attention = MultiHeadAttention(
            config.lstm_dim, config.lstm_dim, config.lstm_dim, d, config.encoder_heads
        )
        self.gate = GatedNorm(d, d)

    def forward(self, pooled: Tensor, valid: Tensor) -> Tensor:
        b, n, h, c = pooled.shape
        hidden, _ = self.lstm(pooled.reshape(b * n, h, c))
        heads = self.attention.self_heads(hidden, valid.reshape(b * n, h))
        out = self.attention.out  # alpha = out(heads), composed with the GLU's product
        return self.gate.after_linear(heads, out.weight, out.bias).reshape(b, n, h, -1)
