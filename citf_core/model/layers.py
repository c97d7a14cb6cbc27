"""Small building blocks shared by the CITF modules and the LSTM baseline.

Shapes use S = independent sequences (for example B * N agents), T = tokens, C = channels.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional


def key_bias(key_ok: Tensor, like: Tensor) -> Tensor:
    """Additive attention mask: 0 where a key is kept, -1e9 where it is excluded.

    Finite rather than -inf, so a row whose keys are all excluded (a padded agent) gives a
    uniform softmax instead of NaN; that row's output is discarded downstream.
    """
    return torch.zeros(key_ok.shape, dtype=like.dtype, device=like.device).masked_fill(
        ~key_ok, -1e9
    )


def linear_rows(x: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
    """``functional.linear(x, weight, bias)``: x (..., C_in) -> (..., C_out) as one
    product over the 2-D rows.

    The LSTMs' batch-first outputs are strided (time-major underneath): a Linear on such a
    3-D input runs a batched product per sequence, on 2-D rows one copy and one ``addmm``
    (``bench/kernels.py`` times it against ``mm`` plus an in-place bias)."""
    if x.dim() < 2:
        return functional.linear(x, weight, bias)
    rows = functional.linear(x.reshape(-1, x.shape[-1]), weight, bias)
    return rows.unflatten(0, x.shape[:-1])


class RowLinear(nn.Linear):
    """``nn.Linear`` (the same parameters and function) computed by :func:`linear_rows`."""

    def forward(self, x: Tensor) -> Tensor:
        return linear_rows(x, self.weight, self.bias)


def mlp(in_dim: int, out_dim: int) -> nn.Sequential:
    """phi_MLP: the paper describes it as "a fully connected layer"; Linear + ReLU.

    The ReLU works in place on the Linear's fresh output (nothing else holds it): one
    pass over memory fewer per token."""
    return nn.Sequential(RowLinear(in_dim, out_dim), nn.ReLU(inplace=True))


class GatedNorm(nn.Module):
    """LN(MLP(GLU(alpha))), eqs. 14-15: (..., C_in) -> (..., C_out).

    GLU(alpha) = (alpha W1 + b1) * sigmoid(alpha W2 + b2); one Linear holds both halves
    (rows [W1; W2], as ``functional.glu`` splits them), applied as two products: the halves
    of one (..., 2 C) output are strided, and element-wise kernels on strided halves are slow.
    """

    def __init__(self, in_dim: int, out_dim: int) -> None:
        super().__init__()
        self.glu = nn.Linear(in_dim, 2 * in_dim)
        self.mlp = mlp(in_dim, out_dim)
        self.norm = nn.LayerNorm(out_dim)

    def forward(self, alpha: Tensor) -> Tensor:
        return self._gated(alpha, self.glu.weight, self.glu.bias)

    def after_linear(self, x: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
        """``forward(functional.linear(x, weight, bias))`` with the two products composed
        into one: the same function (nothing nonlinear between them), one product fewer
        per token. x (..., C_x), weight (C_in, C_x), bias (C_in)."""
        w = torch.matmul(self.glu.weight, weight)
        b = torch.matmul(self.glu.weight, bias) + self.glu.bias
        return self._gated(x, w, b)

    def _gated(self, x: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
        c = weight.shape[0] // 2
        value = linear_rows(x, weight[:c], bias[:c])
        gate = torch.sigmoid(linear_rows(x, weight[c:], bias[c:]))
        return self.norm(self.mlp(value * gate))


class MultiHeadAttention(nn.Module):
    """Scaled dot-product attention with separate query, key and value inputs.

    q_in (S, Tq, Cq), k_in (S, Tk, Ck), v_in (S, Tk, Cv), key_valid (S, Tk) bool
    -> (S, Tq, dim). The concat-then-project output equals the paper's sum of heads
    (alpha = sum_i head_i) when each head carries its block of the output projection.
    ``heads`` and ``self_heads`` stop before that projection (``out``), for a caller
    that composes it with the next linear map (:meth:`GatedNorm.after_linear`).
    """

    def __init__(self, q_dim: int, k_dim: int, v_dim: int, dim: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.head_dim = dim // heads
        self.q = RowLinear(q_dim, dim)
        self.k = RowLinear(k_dim, dim)
        self.v = RowLinear(v_dim, dim)
        self.out = nn.Linear(dim, dim)

    def _split(self, x: Tensor) -> Tensor:
        """(S, T, heads * head_dim) -> (S, heads, T, head_dim)."""
        s, t, _ = x.shape
        return x.reshape(s, t, self.heads, self.head_dim).transpose(1, 2)

    def forward(self, q_in: Tensor, k_in: Tensor, v_in: Tensor, key_valid: Tensor) -> Tensor:
        return self.out(self.heads_of(q_in, k_in, v_in, key_valid))

    def self_attention(self, x: Tensor, valid: Tensor) -> Tensor:
        """forward(x, x, x, valid) with the three projections as one matrix product."""
        return self.out(self.self_heads(x, valid))

    def heads_of(self, q_in: Tensor, k_in: Tensor, v_in: Tensor, key_valid: Tensor) -> Tensor:
        """forward without the output projection: (S, Tq, dim), the heads side by side."""
        return self._attend(self.q(q_in), self.k(k_in), self.v(v_in), key_valid)

    def self_heads(self, x: Tensor, valid: Tensor) -> Tensor:
        """self_attention without the output projection: (S, T, dim)."""
        weight = torch.cat([self.q.weight, self.k.weight, self.v.weight], dim=0)
        bias = torch.cat([self.q.bias, self.k.bias, self.v.bias], dim=0)
        # linear_rows: one product over 2-D rows, not a batched one per strided sequence
        q, k, v = linear_rows(x, weight, bias).chunk(3, dim=-1)
        return self._attend(q, k, v, valid)

    def _attend(self, q: Tensor, k: Tensor, v: Tensor, key_valid: Tensor) -> Tensor:
        s, t = q.shape[0], q.shape[1]
        bias = key_bias(key_valid[:, None, None, :], q)
        mixed = functional.scaled_dot_product_attention(
            self._split(q), self._split(k), self._split(v), attn_mask=bias
        )
        return mixed.transpose(1, 2).reshape(s, t, -1)


class TokenGroupNorm(nn.Module):
    """GroupNorm over the channels of every token: (S, T, C) -> (S, T, C).

    Computed as a layer norm over each group's C / G channels, then the per-channel
    affine map: the same function as ``nn.GroupNorm`` on the (S * T, C) rows (its
    parameters, so checkpoints are unchanged), whose CPU kernel is the slower of the two."""

    def __init__(self, groups: int, channels: int) -> None:
        super().__init__()
        self.norm = nn.GroupNorm(groups, channels)

    def forward(self, x: Tensor) -> Tensor:
        s, t, c = x.shape
        width = c // self.norm.num_groups
        y = functional.layer_norm(x.reshape(-1, width), [width], eps=self.norm.eps)
        return torch.addcmul(self.norm.bias, y.reshape(s, t, c), self.norm.weight)


def gaussian_params(raw: Tensor, mu_scale_m: float = 1.0) -> tuple[Tensor, Tensor, Tensor]:
    """(..., 5) unconstrained -> mu (..., 2), sigma (..., 2) > 0, rho (...) in (-1, 1).

    mu = mu_scale_m * raw: futures reach ~150 m in 5 s while a freshly initialised head
    outputs O(1), so the scale saves the head's weights a long climb (a fixed
    reparameterisation of the last Linear, nothing learned).
    sigma = softplus + 1e-3 m rather than exp: exp of an untrained head overflows the NLL.
    """
    mu = raw[..., 0:2] * mu_scale_m
    sigma = softplus(raw[..., 2:4]) + 1e-3
    rho = torch.tanh(raw[..., 4]) * (1.0 - 1e-4)
    return mu, sigma, rho


def softplus(x: Tensor) -> Tensor:
    """log(1 + exp(x)) as max(x, 0) + log1p(exp(-|x|)): the same function, in element-wise
    operators that ONNX Runtime vectorises, as its Softplus kernel is not
    (docs/performance.md, the step-major Leanformer)."""
    return torch.relu(x) + torch.log1p(torch.exp(-torch.abs(x)))


def uniform_maneuvers(batch: int, like: Tensor) -> tuple[Tensor, Tensor]:
    """(B, 3), (B, 3) uniform maneuver probabilities, for models that do not predict them."""
    uniform = torch.full((batch, 3), 1.0 / 3.0, dtype=like.dtype, device=like.device)
    return uniform, uniform.clone()
