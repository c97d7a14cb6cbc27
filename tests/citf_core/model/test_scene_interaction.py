"""The scene Leanformer's step-major forward against the equations computed slot by slot."""

from __future__ import annotations

import pytest
import torch
from torch import Tensor
from torch.nn import functional

from citf_core.model.config import CITFConfig
from citf_core.model.layers import key_bias
from citf_core.model.leanformer import compress_time
from citf_core.model.scene_interaction import SceneLeanformer


def slot_by_slot(
    m: SceneLeanformer,
    tokens: Tensor,
    rows: Tensor,
    slot_ok: Tensor,
    pair: Tensor,
    slot_valid: Tensor,
    l_q: Tensor | None,
    l_k: Tensor | None,
) -> Tensor:
    """Eqs. 32-38 with every pair token built and projected on its own: key input
    O_j + L_k,i + E_k r_ij, value input O_j + E_v r_ij, each through its MLP and W, masked,
    compressed along time by U_i or F_i per head, then the target's queries attend."""
    b, _, h = slot_valid.shape
    d = tokens.shape[-1]
    gathered = tokens[rows]  # (B, S, H, d)
    k_in = gathered + functional.linear(pair, m.pair_k.weight)
    if l_k is not None:
        k_in = k_in + l_k[:, None]
    v_in = gathered + functional.linear(pair, m.pair_v.weight)
    step = slot_valid[..., None].to(tokens.dtype)
    k_all = m.w_k(torch.relu(m.key_in(k_in)))
    v_all = m.w_v(torch.relu(m.value_in(v_in)))
    keys = compress_time(k_all * step, m.u, m.heads, m.head_dim)
    values = compress_time(v_all * step, m.f, m.heads, m.head_dim)
    target = tokens[rows[:, 0]]
    q = m.w_q(m.pre_q(target if l_q is None else target + l_q))
    q_heads = q.reshape(b, h, m.heads, m.head_dim).transpose(1, 2)
    key_ok = slot_ok[:, :, None].expand(-1, -1, m.u.shape[1]).reshape(b, 1, 1, -1)
    mixed = functional.scaled_dot_product_attention(
        q_heads, keys, values, attn_mask=key_bias(key_ok, q)
    )
    heads_sum = m.out(mixed.transpose(1, 2).reshape(b, h, d))
    return heads_sum + torch.cat([m.skip_q(q), m.skip_v(v_all[:, 0])], dim=-1)


def inputs(seed: int) -> tuple[Tensor, ...]:
    """A scene of 9 vehicles, 5 targets of 4 slots, padding slots and unobserved steps:
    tokens, rows, slot_ok, the slot-major pair (zero where unobserved), its step-major form
    (noise where unobserved), its scale, the vehicles' and the slots' validity."""
    g = torch.Generator().manual_seed(seed)
    c = CITFConfig()
    v, b, s, h, d = 9, 5, 4, c.history_steps, c.lean_dim
    tokens = torch.randn(v, h, d, generator=g)
    rows = torch.randint(0, v, (b, s), generator=g)
    rows[:, 0] = torch.arange(b)
    slot_ok = torch.rand(b, s, generator=g) > 0.3
    slot_ok[:, 0] = True
    valid = torch.rand(v, h, generator=g) > 0.2
    slot_valid = valid[rows] & slot_ok[:, :, None]
    pair = torch.randn(b, s, h, 6, generator=g) * slot_valid[..., None]
    noise = 5.0 * torch.randn(b, s, h, 6, generator=g) * (~slot_valid)[..., None]
    steps = (pair + noise).reshape(b * s, h, 6).transpose(0, 1)
    scale = torch.rand(6, generator=g) + 0.5
    return tokens, rows, slot_ok, pair, steps, scale, valid, slot_valid


@pytest.mark.parametrize("with_targets_terms", [True, False])
def test_step_major_forward_equals_the_slot_by_slot_equations(with_targets_terms: bool) -> None:
    """Also: what a padding slot or an unobserved step holds (noise here) does not enter."""
    torch.manual_seed(0)
    c = CITFConfig()
    m = SceneLeanformer(c).eval()
    tokens, rows, slot_ok, pair, steps, scale, valid, slot_valid = inputs(1)
    b, h, d = rows.shape[0], c.history_steps, c.lean_dim
    l_q, l_k = (torch.randn(b, h, d), torch.randn(b, h, d)) if with_targets_terms else (None, None)
    with torch.no_grad():
        got = m(tokens, rows, slot_ok, steps, scale, valid, l_q, l_k)
        expected = slot_by_slot(m, tokens, rows, slot_ok, pair / scale, slot_valid, l_q, l_k)
        scripted = torch.jit.script(m)(tokens, rows, slot_ok, steps, scale, valid, l_q, l_k)
    torch.testing.assert_close(got, expected, atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(scripted, got, atol=1e-6, rtol=1e-5)


def test_padding_slots_read_nothing_of_the_row_they_point_at() -> None:
    torch.manual_seed(0)
    m = SceneLeanformer(CITFConfig()).eval()
    tokens, rows, slot_ok, _, steps, scale, valid, _ = inputs(2)
    other = rows.clone()
    other[~slot_ok] = (rows[~slot_ok] + 1) % tokens.shape[0]
    with torch.no_grad():
        a = m(tokens, rows, slot_ok, steps, scale, valid, None, None)
        b = m(tokens, other, slot_ok, steps, scale, valid, None, None)
    torch.testing.assert_close(a, b, atol=1e-6, rtol=1e-5)
