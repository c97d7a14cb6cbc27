"""Interaction-Aware Module: the Leanformer (eqs. 32-38), and the Model D replacement.

Shapes: B targets, N agent slots (0 = target), H = n history tokens per agent, k the
low-rank length, d_z the token width. Only the target's queries are computed: the decoder
needs the target's output, and the other rows of the self-attention would be discarded.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.nn import functional

from citf_core.model.config import CITFConfig
from citf_core.model.layers import RowLinear, key_bias, mlp


def compress_time(x: Tensor, proj: Tensor, heads: int, head_dim: int) -> Tensor:
    """(B, N, H, heads * head_dim) tokens and per-head (heads, k, H) projections ->
    (B, heads, N * k, head_dim): the Linformer's U_i K W_i (or F_i V W_i) of every agent."""
    b, n_agents, h, _ = x.shape
    x = x.reshape(b, n_agents, h, heads, head_dim).permute(0, 3, 1, 2, 4)
    low = torch.matmul(proj[None, :, None], x)  # (B, heads, N, k, head_dim)
    return low.reshape(b, heads, -1, head_dim)


class Leanformer(nn.Module):
    """tokens O (B, N, H, d_z), the target's L_q and L_k (B, H, d_z) or None, valid
    (B, N, H), agent_valid (B, N) -> O_bar (B, H, d_z).

    Per head i, keys and values of each agent are compressed along time by learned U_i,
    F_i (k x n, shared by all agents, so the result does not depend on slot order); the
    target's n queries then attend over the N * k compressed tokens of all real agents.
    """

    def __init__(self, config: CITFConfig) -> None:
        super().__init__()
        d, self.heads, n, k = (
            config.lean_dim,
            config.lean_heads,
            config.history_steps,
            config.lean_rank,
        )
        self.head_dim = d // self.heads
        self.pre_q, self.pre_k, self.pre_v = mlp(d, d), mlp(d, d), mlp(d, d)
        # W^Q of eq. 33 followed by the per-head W_i^Q of eq. 36 is one linear map; the
        # same holds for K and V, so each pair is a single Linear.
        self.w_q, self.w_k, self.w_v = nn.Linear(d, d), RowLinear(d, d), RowLinear(d, d)
        self.u = nn.Parameter(torch.randn(self.heads, k, n) / math.sqrt(n))
        self.f = nn.Parameter(torch.randn(self.heads, k, n) / math.sqrt(n))
        self.out = nn.Linear(d, d)
        self.skip_q = mlp(d, d - d // 2)
        self.skip_v = mlp(d, d // 2)

    def _compress(self, x: Tensor, proj: Tensor) -> Tensor:
        """(B, N, H, d) -> (B, heads, N * k, head_dim): U_i K W_i or F_i V W_i per head."""
        return compress_time(x, proj, self.heads, self.head_dim)

    def forward(
        self,
        tokens: Tensor,
        l_q: Tensor | None,
        l_k: Tensor | None,
        valid: Tensor,
        agent_valid: Tensor,
    ) -> Tensor:
        b, _, h, d = tokens.shape
        q_in = tokens[:, 0] if l_q is None else tokens[:, 0] + l_q  # target's queries only
        k_in = tokens if l_k is None else tokens + l_k[:, None]  # broadcast over agents
        step = valid[..., None].to(tokens.dtype)  # unobserved steps must not enter U_i, F_i
        q = self.w_q(self.pre_q(q_in))  # (B, H, d)
        keys = self._compress(self.w_k(self.pre_k(k_in)) * step, self.u)
        v_all = self.w_v(self.pre_v(tokens))  # (B, N, H, d); the target's row is reused below
        values = self._compress(v_all * step, self.f)
        q_heads = q.reshape(b, h, self.heads, self.head_dim).transpose(1, 2)
        k_len = self.u.shape[1]
        key_ok = agent_valid[:, :, None].expand(-1, -1, k_len).reshape(b, 1, 1, -1)
        # eqs. 36-37: softmax(Q W_i (U_i K W_i)^T / sqrt(d_k)) F_i V W_i, per head
        mixed = functional.scaled_dot_product_attention(
            q_heads, keys, values, attn_mask=key_bias(key_ok, q)
        )
        heads_sum = self.out(mixed.transpose(1, 2).reshape(b, h, d))  # = sum_i head_i W_i^O
        return heads_sum + torch.cat([self.skip_q(q), self.skip_v(v_all[:, 0])], dim=-1)


class MeanPoolInteraction(nn.Module):
    """Model D: no Leanformer; target tokens ‖ masked mean over agents -> Linear -> (B, H, d_z).

    Kept minimal on purpose, so that Model D loses the attention, not all neighbour input.
    """

    def __init__(self, config: CITFConfig) -> None:
        super().__init__()
        self.proj = nn.Linear(2 * config.lean_dim, config.lean_dim)

    def forward(self, tokens: Tensor, agent_valid: Tensor) -> Tensor:
        weight = agent_valid.to(tokens.dtype)[:, :, None, None]
        mean = (tokens * weight).sum(dim=1) / weight.sum(dim=1).clamp(min=1.0)
        return self.proj(torch.cat([tokens[:, 0], mean], dim=-1))
