"""The five per-frame graph centralities of FEATURES.md, vectorised with numpy.

The reference is NetworkX (see the table in FEATURES.md); these implementations are held to
it within 1e-6 by the tests. Shortest paths come from scipy's C Floyd–Warshall; the rest is
dense linear algebra on the non-isolated vehicles only (isolated vehicles have known values:
closeness 0, eigenvector 0, betweenness 0, power 1, katz 1).

Two shortest paths tie when their lengths agree within ``TIE_RTOL`` (relative, far below
any physical difference); NetworkX compares float sums exactly, which splits exactly
collinear vehicles (common in simulated lanes) or not depending on rounding. A tolerance
makes the result stable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse.csgraph import floyd_warshall

TIE_RTOL = 1e-13  # ~500 ulp: float sums of a few path lengths agree to far better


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
        adj = adjacency[sub]
        weights = np.where(adj, distance_m[sub], 0.0)
        # A masked input skips scipy's slow dense validation; symmetric, so "directed" is
        # only a cheaper code path with the same result.
        paths = floyd_warshall(np.ma.MaskedArray(weights, mask=~adj), directed=True)
        closeness[active] = _closeness(paths, n)
        betweenness[active] = _betweenness(paths, weights, adj, n)
        eigenvector[active], power[active], katz[active] = _spectral(adj, _components(paths))
    return Centralities(closeness, eigenvector, betweenness, power, katz)


def _closeness(paths: np.ndarray, n_total: int) -> np.ndarray:
    """nx.closeness_centrality(wf_improved=True) from all-pairs distances (m, m)."""
    reachable = np.isfinite(paths)
    others = reachable.sum(axis=1) - 1.0
    total = np.where(reachable, paths, 0.0).sum(axis=1)
    return (others / total) * (others / (n_total - 1))


def _betweenness(
    paths: np.ndarray, weights: np.ndarray, adj: np.ndarray, n_total: int
) -> np.ndarray:
    """Normalised shortest-path betweenness (nx, weight = distance) over (m, m) inputs.

    v lies on a shortest s-t path iff D[s,v] + D[v,t] == D[s,t]; the share of s-t paths
    through v is sigma[s,v] * sigma[v,t] / sigma[s,t], sigma counting shortest paths.
    """
    m = paths.shape[0]
    if n_total <= 2 or m <= 2:
        return np.zeros(m)
    via = paths[:, :, None] + paths[None, :, :]  # [s, v, t] = D[s,v] + D[v,t] >= D[s,t]
    limit = np.where(np.isfinite(paths), paths * (1.0 + TIE_RTOL), -1.0)  # -1: unreachable
    on_path = via <= limit[:, None, :]
    idx = np.arange(m)
    on_path[idx, idx, :] = False  # v == s
    on_path[:, idx, idx] = False  # v == t
    # count[v, t]: sources s whose shortest path to t passes v. Every reachable (s, t)
    # has at least one last hop (u, t) on a tight edge; exactly one for all pairs means no
    # two shortest paths tie, and then sigma is 1 wherever a path exists.
    count = on_path.sum(axis=0)
    tight = adj & (weights <= paths * (1.0 + TIE_RTOL))
    pairs = np.isfinite(paths).sum() - m
    if int((count * tight).sum()) + int(tight.sum()) == pairs:
        through = count.sum(axis=1).astype(np.float64)
    else:
        sigma = _path_counts(m, tight, on_path)
        share = sigma[:, :, None] * sigma[None, :, :] / np.where(sigma > 0, sigma, 1.0)[:, None, :]
        through = np.where(on_path, share, 0.0).sum(axis=(0, 2))
    return through / ((n_total - 1) * (n_total - 2))


def _path_counts(m: int, tight: np.ndarray, on_path: np.ndarray) -> np.ndarray:
    """sigma[s, t], the number of shortest s-t paths, propagated hop by hop.

    The last edge (u, t) of a shortest s-t path is tight (w_ut == D[u,t]) with u = s or u
    interior, so sigma[s, t] = sum over such u of sigma[s, u].
    """
    sigma = np.eye(m)
    step = (on_path | np.eye(m, dtype=bool)[:, :, None]) & tight[None, :, :]
    for _ in range(m):
        nxt = np.eye(m) + np.einsum("su,sut->st", sigma, step)
        if np.array_equal(nxt, sigma):
            break
        sigma = nxt
    return sigma


def _components(paths: np.ndarray) -> np.ndarray:
    """(m,) component label per vertex, 0..C-1, from the finiteness of all-pairs distances."""
    first_reachable = np.isfinite(paths).argmax(axis=1)
    return np.unique(first_reachable, return_inverse=True)[1].reshape(-1)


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
