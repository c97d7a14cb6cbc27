"""The five per-frame graph centralities of FEATURES.md.

The reference is NetworkX (see the table in FEATURES.md); these implementations are held to
it within 1e-6 by the tests. Shortest paths, closeness and betweenness are the compiled
loops of :mod:`citf_core.features.kernels`; eigenvector, subgraph and Katz centrality are
one LAPACK eigendecomposition. Only non-isolated vehicles enter (isolated vehicles have
known values: closeness 0, eigenvector 0, betweenness 0, power 1, katz 1).

Two shortest paths tie when their lengths agree within ``kernels.TIE_RTOL`` (relative, far below
any physical difference); NetworkX compares float sums exactly, which splits exactly
collinear vehicles (common in simulated lanes) or not depending on rounding. A tolerance
makes the result stable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from citf_core.features.kernels import graph_kernel


@dataclass(frozen=True)
class Centralities:
    """Per-vehicle centralities of one frame, each (N,) float64."""

    closeness: np.ndarray
    eigenvector: np.ndarray
    betweenness: np.ndarray
    power: np.ndarray
    katz: np.ndarray


def scene_centralities(adjacency: np.ndarray, distance_m: np.ndarray) -> Centralities:
    """Closeness, eigenvector, betweenness, power (subgraph) and Katz centrality.

    adjacency: (N, N) bool, symmetric, no self loops. distance_m: (N, N) edge lengths
    (used where adjacency is True).
    """
    n = adjacency.shape[0]
    closeness, eigenvector, betweenness = np.zeros(n), np.zeros(n), np.zeros(n)
    power, katz = np.ones(n), np.ones(n)
    has_edge = adjacency.any(axis=1)
    if has_edge.any():
        # Most frames have no isolated vehicle: skip the copies then.
        active: Any = slice(None) if has_edge.all() else np.flatnonzero(has_edge)
        sub = np.ix_(active, active) if isinstance(active, np.ndarray) else (active, active)
        adj = np.ascontiguousarray(adjacency[sub])
        dist = np.ascontiguousarray(distance_m[sub], dtype=np.float64)
        closeness[active], betweenness[active], labels = graph_kernel(adj, dist, n)
        eigenvector[active], power[active], katz[active] = _spectral(adj, labels)
    return Centralities(closeness, eigenvector, betweenness, power, katz)


def _spectral(adj: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvector (per component), subgraph and Katz centrality from one eigh.

    Adding a distinct constant to the diagonal block of each connected component leaves
    its eigenvectors unchanged but separates the components' spectra, so one symmetric
    eigendecomposition yields every component's Perron vector without mixing equal
    eigenvalues of different components; eigenvalues are recovered by removing the shift.
    """
    a = adj.astype(np.float64)
    n_comp = int(labels.max()) + 1
    spacing = 2.0 * a.sum(axis=1).max() + 1.0
    shift = labels * spacing
    values, vectors = np.linalg.eigh(a + np.diag(shift))
    sizes = np.bincount(labels, minlength=n_comp)
    eig_comp = np.repeat(np.arange(n_comp), sizes)  # eigenvalues ascend component by component
    lam = values - eig_comp * spacing
    perron_idx = np.cumsum(sizes) - 1
    perron = vectors[:, perron_idx]  # (m, n_comp), column c supported on component c
    perron = perron * np.sign(perron.sum(axis=0))
    eigenvector = np.abs(perron[np.arange(adj.shape[0]), labels])
    power = (vectors**2) @ np.exp(lam)
    alpha = 0.5 / max(lam.max(), 1.0)
    katz = vectors @ (vectors.sum(axis=0) / (1.0 - alpha * lam))
    return eigenvector, power, katz
