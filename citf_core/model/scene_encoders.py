"""The per-vehicle encoders of the scene-centric CITF: safety over the scene's graph.

Shapes: V vehicles, K neighbours per vehicle, H history steps, C channels. The graph of
eq. 11 is, at each step, the 0/1 radius graph (eq. 16) restricted to each vehicle's K
nearest vehicles (``neighbors``, the sampler's table): every vehicle is a node once, so
its encoding is shared by every target that sees it.
"""

from __future__ import annotations

import torch
from torch import Tensor

from citf_core.model.safety import SafetyAssessment


def neighbour_adjacency(
    xy_m: Tensor, valid: Tensor, neighbors: Tensor, radius_m: float, self_weight: float
) -> tuple[Tensor, Tensor]:
    """D~^-1/2 (A + lambda_A I) D~^-1/2 of eq. 11 on the neighbour table: xy (V, H, 2),
    valid (V, H), neighbors (V, K) -> edge weights (V, K, H) and self weights (V, H).

    A_vj = 1 where j is one of v's K nearest, both are observed at that step and within
    ``radius_m``; D~ counts each vehicle's own edges plus lambda_A (its self loop), so an
    isolated or unobserved vehicle keeps weight 1 on itself, as a padded slot does in the
    target-centric GCN.
    """
    nb = neighbors.clamp(min=0)
    ok = (neighbors >= 0)[:, :, None] & valid[nb] & valid[:, None, :]
    dist = torch.linalg.vector_norm(xy_m[nb] - xy_m[:, None], dim=-1)  # (V, K, H)
    edge = (ok & (dist <= radius_m)).to(xy_m.dtype)
    inv_sqrt = (edge.sum(dim=1) + self_weight).rsqrt()  # (V, H)
    return inv_sqrt[:, None, :] * edge * inv_sqrt[nb], self_weight * inv_sqrt * inv_sqrt


def propagate(z: Tensor, edge_w: Tensor, self_w: Tensor, neighbors: Tensor) -> Tensor:
    """A_hat Z: z (V, H, C), weights of :func:`neighbour_adjacency` -> (V, H, C)."""
    gathered = z[neighbors.clamp(min=0)]  # (V, K, H, C); padding has weight 0
    return self_w[..., None] * z + (edge_w[..., None] * gathered).sum(dim=1)


class SceneSafetyAssessment(SafetyAssessment):
    """Quantitative Safety Assessment (eqs. 11-15) of every vehicle once: safety (V, H, 5),
    scene-frame xy (V, H, 2), valid (V, H), neighbors (V, K) -> (V, H, C_enc). The same
    layers as :class:`SafetyAssessment`; only the graph differs (module docstring)."""

    def encode(self, safety: Tensor, xy_m: Tensor, valid: Tensor, neighbors: Tensor) -> Tensor:
        edge_w, self_w = neighbour_adjacency(
            xy_m, valid, neighbors, self.radius_m, self.self_weight
        )
        z = self.embed(safety)  # Z^0: (V, H, E)
        layers: list[Tensor] = []
        for layer in self.gcn:
            z = torch.relu(propagate(layer(z), edge_w, self_w, neighbors))
            layers.append(z)
        # eq. 12 with k = 2: Q from Z^3, K from Z^2, V from Z^1 (attention over time)
        heads = self.attention.heads_of(
            self.pre_q(layers[2]), self.pre_k(layers[1]), self.pre_v(layers[0]), valid
        )
        out = self.attention.out  # alpha = out(heads), composed with the GLU's product
        return self.gate.after_linear(heads, out.weight, out.bias)
