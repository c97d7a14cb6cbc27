"""Building blocks: attention masking and fusion, Gaussian parameter transforms."""

from __future__ import annotations

import pytest
import torch

from citf_core.model.layers import (
    GatedNorm,
    MultiHeadAttention,
    RowLinear,
    TokenGroupNorm,
    gaussian_params,
)


def test_fused_self_attention_equals_forward() -> None:
    torch.manual_seed(0)
    attn = MultiHeadAttention(8, 8, 8, 8, heads=2)
    x, valid = torch.randn(3, 5, 8), torch.rand(3, 5) > 0.3
    valid[:, 0] = True
    assert torch.allclose(attn.self_attention(x, valid), attn(x, x, x, valid), atol=1e-6)


def test_masked_keys_are_ignored() -> None:
    torch.manual_seed(0)
    attn = MultiHeadAttention(4, 4, 4, 8, heads=2)
    q, k = torch.randn(2, 3, 4), torch.randn(2, 6, 4)
    valid = torch.tensor([[True, True, False, True, False, False]] * 2)
    changed = k.clone()
    changed[:, ~valid[0]] = 1e3
    assert torch.allclose(attn(q, k, k, valid), attn(q, changed, changed, valid), atol=1e-6)


def test_fully_masked_row_stays_finite() -> None:
    attn = MultiHeadAttention(4, 4, 4, 4, heads=1)
    x = torch.randn(1, 3, 4)
    assert torch.isfinite(attn(x, x, x, torch.zeros(1, 3, dtype=torch.bool))).all()


def test_gated_norm_is_layer_normalised() -> None:
    out = GatedNorm(6, 10)(torch.randn(4, 7, 6) * 50)
    assert out.shape == (4, 7, 10)
    assert torch.allclose(out.mean(dim=-1), torch.zeros(4, 7), atol=1e-5)


def test_gated_norm_is_the_glu_of_eq_14() -> None:
    """LN(MLP(GLU(alpha))) with GLU's first half the value and its second the gate, as
    ``functional.glu`` splits one Linear's output (the state dicts rely on that order)."""
    torch.manual_seed(0)
    gate = GatedNorm(6, 10)
    alpha = torch.randn(4, 7, 6)
    expected = gate.norm(gate.mlp(torch.nn.functional.glu(gate.glu(alpha), dim=-1)))
    assert torch.allclose(gate(alpha), expected, atol=1e-6)


def test_gated_norm_after_linear_equals_linear_then_forward() -> None:
    torch.manual_seed(0)
    gate, before = GatedNorm(6, 10), torch.nn.Linear(8, 6)
    x = torch.randn(4, 7, 8)
    folded = gate.after_linear(x, before.weight, before.bias)
    assert torch.allclose(folded, gate(before(x)), atol=1e-5)


def test_attention_heads_are_forward_before_the_output_projection() -> None:
    torch.manual_seed(0)
    attn = MultiHeadAttention(8, 8, 8, 8, heads=2)
    x, valid = torch.randn(3, 5, 8), torch.rand(3, 5) > 0.3
    assert torch.allclose(attn.out(attn.heads_of(x, x, x, valid)), attn(x, x, x, valid))
    assert torch.allclose(attn.out(attn.self_heads(x, valid)), attn(x, x, x, valid), atol=1e-6)


def test_self_attention_of_a_strided_input_equals_the_contiguous_one() -> None:
    """LSTM outputs are batch-first views of time-major memory: the rows must not mix."""
    torch.manual_seed(0)
    attn = MultiHeadAttention(8, 8, 8, 8, heads=2)
    time_major = torch.randn(5, 3, 8)
    strided = time_major.transpose(0, 1)  # (3, 5, 8), not contiguous
    valid = torch.ones(3, 5, dtype=torch.bool)
    expected = attn.self_attention(strided.contiguous(), valid)
    assert torch.allclose(attn.self_attention(strided, valid), expected, atol=1e-6)


def test_gaussian_params_respect_their_ranges() -> None:
    raw = torch.tensor([[1.0, -2.0, -100.0, 100.0, 100.0], [0.0, 0.0, 0.0, 0.0, -100.0]])
    mu, sigma, rho = gaussian_params(raw)
    assert torch.equal(mu, raw[:, :2])
    assert (sigma > 0).all() and torch.isfinite(sigma).all()
    assert (rho.abs() < 1).all()


def test_mu_scale_multiplies_only_the_mean() -> None:
    raw = torch.randn(4, 5)
    mu, sigma, rho = gaussian_params(raw, mu_scale_m=10.0)
    base = gaussian_params(raw)
    assert torch.allclose(mu, 10.0 * base[0])
    assert torch.equal(sigma, base[1]) and torch.equal(rho, base[2])


def test_token_group_norm_is_group_norm_per_token() -> None:
    torch.manual_seed(0)
    norm = TokenGroupNorm(4, 12)
    with torch.no_grad():
        norm.norm.weight.normal_()
        norm.norm.bias.normal_()
    x = torch.randn(3, 5, 12) * 7 + 2
    want = norm.norm(x.reshape(15, 12)).reshape(3, 5, 12)
    torch.testing.assert_close(norm(x), want, atol=1e-5, rtol=1e-5)
    strided = torch.randn(5, 3, 12).transpose(0, 1)  # an LSTM's batch-first output
    torch.testing.assert_close(norm(strided), norm(strided.contiguous()))


@pytest.mark.parametrize("shape", [(3,), (4, 3), (2, 4, 3), (2, 5, 4, 3), (0, 3), (2, 0, 3)])
def test_row_linear_is_linear(shape: tuple[int, ...]) -> None:
    torch.manual_seed(0)
    layer = RowLinear(3, 2)
    x = torch.randn(*shape)
    want = torch.nn.functional.linear(x, layer.weight, layer.bias)
    for got in (layer(x), torch.jit.script(layer)(x)):
        assert got.shape == want.shape
        torch.testing.assert_close(got, want)
    strided = torch.randn(4, 2, 3).transpose(0, 1)  # an LSTM's batch-first output
    torch.testing.assert_close(
        layer(strided), torch.nn.functional.linear(strided, layer.weight, layer.bias)
    )
