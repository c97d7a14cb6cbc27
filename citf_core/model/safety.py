"""Perceived-Safety-Aware Module: Quantitative Safety Assessment and Driver Behaviour Profiling.

Shapes: B targets, N agent slots (0 = target), H history steps, C channels. Inputs are
already transformed, standardised and zeroed where ``valid`` (B, N, H) is False.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.batch import N_BEHAVIOUR, N_SAFETY
from citf_core.model.config import CITFConfig
from citf_core.model.layers import GatedNorm, MultiHeadAttention, RowLinear, mlp


def normalized_adjacency(
    xy_m: Tensor, valid: Tensor, radius_m: float, self_weight: float
) -> Tensor:
    """D~^-1/2 (A + lambda_A I) D~^-1/2 per step (eq. 11): xy (B, N, H, 2) -> (B, H, N, N).

    A is the 0/1 radius graph of eq. 16 between observed agents. The paper's eq. 16 stores
    the distance as the edge weight, which would make far agents weigh *more* in a GCN;
    the 0/1 graph (the same one the centralities use) avoids that.
    """
    xy = xy_m.transpose(1, 2)  # (B, H, N, 2)
    ok = valid.transpose(1, 2)  # (B, H, N)
    dist = torch.cdist(xy, xy)
    n = xy.shape[2]
    eye = torch.eye(n, dtype=xy.dtype, device=xy.device)
    pair_ok = ok[..., :, None] & ok[..., None, :]
    adjacency = ((dist <= radius_m) & pair_ok).to(xy.dtype) * (1.0 - eye)
    # every node keeps its self loop, so a padded (isolated) node has degree lambda_A > 0
    a_tilde = adjacency + self_weight * eye
    inv_sqrt_deg = a_tilde.sum(dim=-1).rsqrt()
    return inv_sqrt_deg[..., :, None] * a_tilde * inv_sqrt_deg[..., None, :]


def _per_agent(x: Tensor) -> Tensor:
    """(B, N, H, C) -> (B * N, H, C): each agent's history is one sequence."""
    return x.reshape(x.shape[0] * x.shape[1], x.shape[2], x.shape[3])


class SafetyAssessment(nn.Module):
    """Quantitative Safety Assessment (eqs. 11-15): safety (B, N, H, 5) -> (B, N, H, C_enc)."""

    def __init__(self, config: CITFConfig) -> None:
        super().__init__()
        self.radius_m = float(config.graph_radius_m)
        self.self_weight = float(config.gcn_self_weight)
        self.embed = mlp(N_SAFETY, config.embed_dim)
        dims = [config.embed_dim, config.gcn_dim, config.gcn_dim, config.gcn_dim]
        self.gcn = nn.ModuleList([RowLinear(dims[i], dims[i + 1]) for i in range(3)])
        self.pre_q = mlp(config.gcn_dim, config.gcn_dim)
        self.pre_k = mlp(config.gcn_dim, config.gcn_dim)
        self.pre_v = mlp(config.gcn_dim, config.gcn_dim)
        d = config.encoder_dim
        self.attention = MultiHeadAttention(
            config.gcn_dim, config.gcn_dim, config.gcn_dim, d, config.encoder_heads
        )
        self.gate = GatedNorm(d, d)

    def forward(self, safety: Tensor, xy_m: Tensor, valid: Tensor) -> Tensor:
        b, n, h, _ = safety.shape
        a_hat = normalized_adjacency(xy_m, valid, self.radius_m, self.self_weight)
        z = self.embed(safety).transpose(1, 2)  # Z^0: (B, H, N, E)
        layers: list[Tensor] = []
        for layer in self.gcn:
            z = torch.relu(torch.matmul(a_hat, layer(z)))  # A_hat Z W == A_hat (Z W)
            layers.append(z.transpose(1, 2))  # back to (B, N, H, C)
        # eq. 12 with k = 2: Q from Z^3, K from Z^2, V from Z^1 (attention over time)
        q = self.pre_q(_per_agent(layers[2]))
        k = self.pre_k(_per_agent(layers[1]))
        v = self.pre_v(_per_agent(layers[0]))
        heads = self.attention.heads_of(q, k, v, valid.reshape(b * n, h))
        out = self.attention.out  # alpha = out(heads), composed with the GLU's product
        return self.gate.after_linear(heads, out.weight, out.bias).reshape(b, n, h, -1)


class BehaviourProfiling(nn.Module):
    """Driver Behaviour Profiling (eqs. 26-27): behaviour (B, N, H, 18) and the safety
    encoding (B, N, H, C_enc) -> (B, N, H, C_enc)."""

    def __init__(self, config: CITFConfig) -> None:
        super().__init__()
        self.embed_behaviour = mlp(N_BEHAVIOUR, config.embed_dim)
        self.embed_safety = mlp(config.encoder_dim, config.embed_dim)
        self.lstm = nn.LSTM(2 * config.embed_dim, config.lstm_dim, batch_first=True)
        d = config.encoder_dim
        self.attention = MultiHeadAttention(
            config.lstm_dim, config.lstm_dim, config.lstm_dim, d, config.encoder_heads
        )
        self.gate = GatedNorm(d, d)

    def forward(self, behaviour: Tensor, safety_encoded: Tensor, valid: Tensor) -> Tensor:
        b, n, h, _ = behaviour.shape
        steps = torch.cat(
            [self.embed_behaviour(behaviour), self.embed_safety(safety_encoded)], dim=-1
        )
        steps = steps * valid[..., None].to(steps.dtype)
        hidden, _ = self.lstm(_per_agent(steps))
        heads = self.attention.self_heads(hidden, valid.reshape(b * n, h))
        out = self.attention.out  # alpha = out(heads), composed with the GLU's product
        return self.gate.after_linear(heads, out.weight, out.bias).reshape(b, n, h, -1)
