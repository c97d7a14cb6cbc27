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

The pair tokens are laid out step-major, (H, B * S, .): U_i and F_i act along time first,
in one product for every head, slot and channel, then each head's W_i (linear maps
commute), so no transpose of the pair tokens is needed; W_i's bias rides as a last input
channel of 1, and an unobserved step or a padding slot is masked by -1e9 in its vehicle's
row before the ReLU, so no pass over the pair tokens masks them. The same function, in
fewer and cheaper passes over the largest tensors (docs/performance.md, Model).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.nn import functional

from citf_core.batch import N_KINEMATICS
from citf_core.model.config import CITFConfig
from citf_core.model.layers import RowLinear, key_bias, linear_rows, mlp


class SceneLeanformer(nn.Module):
    """vehicle tokens (V, H, d), slot rows (B, S), slot_ok (B, S), raw pair features
    step-major (H, B * S, 6) (:func:`citf_core.model.scene_frames.pair_steps`) and their
    scale (6), vehicle validity (V, H), the targets' L_q and L_k (B, H, d) or None ->
    O_bar (B, H, d)."""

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
        pair_steps: Tensor,
        pair_scale: Tensor,
        valid: Tensor,
        l_q: Tensor | None,
        l_k: Tensor | None,
    ) -> Tensor:
        b, s = rows.shape
        h, d = tokens.shape[1], tokens.shape[2]
        targets = rows[:, 0]
        target = tokens[targets]  # (B, H, d)
        q = self.w_q(self.pre_q(target if l_q is None else target + l_q))
        # padding slots read row V, which is unobserved at every step
        flat = torch.where(slot_ok, rows, tokens.shape[0]).reshape(-1)
        l_k_term = None if l_k is None else functional.linear(l_k, self.key_in.weight)
        k_weight, k_bias = _extended(self.key_in.weight, self.key_in.bias)
        v_weight, v_bias = _extended(self.value_in.weight, self.value_in.bias)
        k_pair = torch.matmul(k_weight, self.pair_k.weight) / pair_scale  # (d + 1, 6)
        v_pair = torch.matmul(v_weight, self.pair_v.weight) / pair_scale  # E acts on r / scale
        k_vehicle = linear_rows(tokens, k_weight, k_bias)  # (V, H, d + 1)
        v_vehicle = linear_rows(tokens, v_weight, v_bias)
        k_in = _step_major(_masked(k_vehicle, valid), flat, pair_steps, k_pair, l_k_term, s)
        v_in = _step_major(_masked(v_vehicle, valid), flat, pair_steps, v_pair, None, s)
        w_k = _with_bias(self.w_k.weight, self.w_k.bias)
        w_v = _with_bias(self.w_v.weight, self.w_v.bias)
        keys = self._compressed(k_in, w_k, self.u, b)
        values = self._compressed(v_in, w_v, self.f, b)
        # the target's own value row (slot 0), unmasked: the skip path reads every step
        own_pair = pair_steps.reshape(h, b, s, -1)[:, :, 0].transpose(0, 1)  # (B, H, 6)
        own_pair = own_pair * valid[targets][..., None].to(own_pair.dtype)
        v_own = v_vehicle[targets] + torch.matmul(own_pair, v_pair.t())
        v_target = functional.linear(torch.relu(v_own), w_v)
        q_heads = q.reshape(b, h, self.heads, self.head_dim).permute(2, 0, 1, 3)
        k_len = self.u.shape[1]
        key_ok = slot_ok[:, None, :].expand(-1, k_len, -1).reshape(1, b, 1, -1)
        mixed = functional.scaled_dot_product_attention(  # (heads, B, H, head_dim)
            q_heads, keys, values, attn_mask=key_bias(key_ok, q)
        )
        heads_sum = self.out(mixed.permute(1, 2, 0, 3).reshape(b, h, d))
        return heads_sum + torch.cat([self.skip_q(q), self.skip_v(v_target)], dim=-1)

    def _compressed(self, x: Tensor, linear: Tensor, proj: Tensor, b: int) -> Tensor:
        """x (H, N, d + 1) step-major MLP outputs, zero where unobserved, else their last
        channel 1, and [W | b] (d, d + 1) -> (heads, B, k * S, head_dim): per head i,
        U_i (or F_i) along time of each slot's masked W_i x + b_i, keys ordered (k, S)
        within a target (attention does not depend on their order)."""
        h, width = x.shape[0], x.shape[2]
        k_len = proj.shape[1]
        # along time first (one product for every head, slot and channel), then W_i: the
        # products commute, and W_i then acts on k rather than H rows of each slot
        low = torch.matmul(proj.reshape(-1, h), x.reshape(h, -1))  # (heads * k, N * (d + 1))
        weight = linear.reshape(self.heads, self.head_dim, width).transpose(1, 2)
        per_head = torch.matmul(low.reshape(self.heads, -1, width), weight)  # (heads, k N, hd)
        per_head = per_head.reshape(self.heads, k_len, b, -1).transpose(1, 2)
        return per_head.reshape(self.heads, b, -1, self.head_dim)


def _extended(weight: Tensor, bias: Tensor) -> tuple[Tensor, Tensor]:
    """The MLP's first Linear W (d, d), b (d) with one more output channel, constant 1:
    (d + 1, d), (d + 1). After the ReLU it carries the next Linear's bias."""
    d = weight.shape[1]
    zero = torch.zeros(1, d, dtype=weight.dtype)
    return torch.cat([weight, zero]), torch.cat([bias, torch.ones(1, dtype=bias.dtype)])


def _masked(per_vehicle: Tensor, valid: Tensor) -> Tensor:
    """(V, H, C) -> (V + 1, H, C): -1e9 in every channel where the vehicle is unobserved
    and in an added row V (padding), so that no pair or target term lifts the ReLU's input
    above 0 there: those steps enter U_i and F_i as 0, the bias channel too."""
    far = torch.full_like(per_vehicle[:1], -1e9)
    return torch.cat([torch.where(valid[..., None], per_vehicle, far), far])


def _with_bias(weight: Tensor, bias: Tensor) -> Tensor:
    """[W | b] (C_out, C_in + 1): the Linear on inputs whose last channel is 1."""
    return torch.cat([weight, bias[:, None]], dim=1)


def _step_major(
    per_vehicle: Tensor,
    flat_rows: Tensor,
    pair_steps: Tensor,
    pair_weight: Tensor,
    target_term: Tensor | None,
    slots: int,
) -> Tensor:
    """ReLU(W O_j + b + W E r_ij [+ W L_k,i]) of every slot at every step, step-major
    (H, N, d + 1): per_vehicle (V + 1, H, d + 1) = W O_j + b from :func:`_masked`,
    flat_rows (N,), pair_steps (H, N, 6) raw r_ij, the pair weight (d + 1, 6),
    target_term (B, H, d) or None. W acts on the V vehicle tokens once, its pair and
    target terms are added before the ReLU."""
    h, n, width = pair_steps.shape[0], pair_steps.shape[1], per_vehicle.shape[-1]
    gathered = torch.index_select(per_vehicle.transpose(0, 1), 1, flat_rows)  # (H, N, d + 1)
    pre = torch.addmm(
        gathered.reshape(-1, width), pair_steps.reshape(-1, pair_steps.shape[-1]), pair_weight.t()
    )
    if target_term is not None:
        extra = functional.pad(target_term, (0, 1)).transpose(0, 1)[:, :, None]
        pre = (pre.reshape(h, -1, slots, width) + extra).reshape(-1, width)
    return torch.relu(pre).reshape(h, n, width)
