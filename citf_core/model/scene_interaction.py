"""The Leanformer of the scene-centric CITF (eqs. 32-38) on shared vehicle tokens.

Shapes: V vehicles, B targets, S = 1 + K slots per target (slot 0 the target), H history
tokens, k the low-rank length, d = d_z the token width.

The target-centric Leanformer feeds key j of target i with O_j + L_k,i and value j with
O_j, O_j computed in i's frame. Here O_j is computed once, in j's own frame, and what
depends on the pair enters beside it: key and value inputs are O_j + L_k,i + E_k r_ij and
O_j + E_v r_ij, r_ij the pair's kinematics seen from i (eq. 29's P_ij: relative
position, velocity and acceleration in i's frame, scaled). The first Linear of each input
MLP acts on that sum, so it is applied to the V vehicle tokens once and its pair and
target terms are added before the ReLU: the same function as projecting every pair token.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.nn import functional

from citf_core.batch import N_KINEMATICS
from citf_core.model.config import CITFConfig
from citf_core.model.layers import RowLinear, key_bias, mlp
from citf_core.model.leanformer import compress_time


class SceneLeanformer(nn.Module):
    """vehicle tokens (V, H, d), slot rows (B, S), slot_ok (B, S), pair features
    (B, S, H, 6), slot step validity (B, S, H), the targets' L_q and L_k (B, H, d) or None
    -> O_bar (B, H, d)."""

    def __init__(self, config: CITFConfig) -> None:
        super().__init__()
        d, self.heads, n, k = (
            config.lean_dim,
            config.lean_heads,
            config.history_steps,
            config.lean_rank,
        )
        self.head_dim = d // self.heads
        self.pre_q = mlp(d, d)
        self.key_in = RowLinear(d, d)  # the Linear of the key MLP (its ReLU after the sum)
        self.value_in = RowLinear(d, d)
        self.pair_k = nn.Linear(N_KINEMATICS, d, bias=False)  # E_k
        self.pair_v = nn.Linear(N_KINEMATICS, d, bias=False)  # E_v
        self.w_q, self.w_k, self.w_v = nn.Linear(d, d), RowLinear(d, d), RowLinear(d, d)
        self.u = nn.Parameter(torch.randn(self.heads, k, n) / math.sqrt(n))
        self.f = nn.Parameter(torch.randn(self.heads, k, n) / math.sqrt(n))
        self.out = nn.Linear(d, d)
        self.skip_q = mlp(d, d - d // 2)
        self.skip_v = mlp(d, d // 2)

    def forward(
        self,
        tokens: Tensor,
        rows: Tensor,
        slot_ok: Tensor,
        pair: Tensor,
        slot_valid: Tensor,
        l_q: Tensor | None,
        l_k: Tensor | None,
    ) -> Tensor:
        b, _, h = slot_valid.shape
        d = tokens.shape[-1]
        target = tokens[rows[:, 0]]  # (B, H, d)
        q = self.w_q(self.pre_q(target if l_q is None else target + l_q))
        step = slot_valid[..., None].to(tokens.dtype)  # unobserved steps must not enter U, F
        k_pre = self.key_in(tokens)[rows] + _pair_term(pair, self.pair_k.weight, self.key_in.weight)
        if l_k is not None:
            k_pre = k_pre + functional.linear(l_k, self.key_in.weight)[:, None]
        keys = compress_time(self.w_k(torch.relu(k_pre)) * step, self.u, self.heads, self.head_dim)
        v_pre = self.value_in(tokens)[rows] + _pair_term(
            pair, self.pair_v.weight, self.value_in.weight
        )
        v_all = self.w_v(torch.relu(v_pre))  # (B, S, H, d); the target's row is reused below
        values = compress_time(v_all * step, self.f, self.heads, self.head_dim)
        q_heads = q.reshape(b, h, self.heads, self.head_dim).transpose(1, 2)
        k_len = self.u.shape[1]
        key_ok = slot_ok[:, :, None].expand(-1, -1, k_len).reshape(b, 1, 1, -1)
        mixed = functional.scaled_dot_product_attention(
            q_heads, keys, values, attn_mask=key_bias(key_ok, q)
        )
        heads_sum = self.out(mixed.transpose(1, 2).reshape(b, h, d))
        return heads_sum + torch.cat([self.skip_q(q), self.skip_v(v_all[:, 0])], dim=-1)


def _pair_term(pair: Tensor, embed: Tensor, linear: Tensor) -> Tensor:
    """W E r_ij: pair (B, S, H, 6), E (d, 6), W (d, d) -> (B, S, H, d) as one (6 -> d)
    product (weights, not modules: TorchScript types a module argument by its first use)."""
    return torch.matmul(pair, torch.matmul(linear, embed).t())
