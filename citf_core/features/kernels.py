"""Compiled (numba) per-frame kernels: pairwise safety terms and the shortest-path measures.

At scene sizes (10-100 vehicles) a frame's features are a few hundred small array
operations, and in numpy their dispatch, not their arithmetic, would be the frame's time.
These loops compile once (cached on disk) and run without the GIL. They are the only
implementation: :mod:`pairwise` and :mod:`centrality` call them, and the tests hold them
to the NetworkX reference of FEATURES.md. Shapes: N vehicles (pairwise), m non-isolated
vehicles (graph). Eigen-decompositions stay in numpy (LAPACK).
"""

from __future__ import annotations

import numpy as np
from numba import njit

TIE_RTOL = 1e-13  # ~500 ulp: float sums of a few path lengths agree to far better


@njit(cache=True, nogil=True)
def pairwise_kernel(
    pos_m: np.ndarray,
    vel_mps: np.ndarray,
    acc_mps2: np.ndarray,
    radius_m: float,
    ttc_max_s: float,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int]:
    """(N, 2) kinematics -> ttc_s, srp, drv (N,), adjacency (N, N) bool, distance_m (N, N),
    and the first coincident pair (i, j) in row-major order, (-1, -1) if none.

    Per pair: TTC_ij = -d^2 / (dp . dv) while closing in (dp . dv < 0); R = exp(-q) with
    q = -(dp . dv) / |dv|^2 (srp, closing in) or q = -(dp . da) / |da|^2 (drv, dp . da < 0);
    only neighbours within radius_m count (FEATURES.md, "Per pair, per frame").
    """
    n = pos_m.shape[0]
    dist = np.zeros((n, n))
    adjacency = np.zeros((n, n), dtype=np.bool_)
    ttc = np.full(n, ttc_max_s)
    srp = np.zeros(n)
    drv = np.zeros(n)
    ci, cj = -1, -1
    for i in range(n):
        min_ttc, min_q_v, min_q_a = np.inf, np.inf, np.inf
        for j in range(n):
            if i == j:
                continue
            dx, dy = pos_m[i, 0] - pos_m[j, 0], pos_m[i, 1] - pos_m[j, 1]
            dist_sq = dx * dx + dy * dy
            if dist_sq == 0.0 and ci < 0:
                ci, cj = i, j
            d = np.sqrt(dist_sq)
            dist[i, j] = d
            if not d <= radius_m:
                continue
            adjacency[i, j] = True
            dvx, dvy = vel_mps[i, 0] - vel_mps[j, 0], vel_mps[i, 1] - vel_mps[j, 1]
            dax, day = acc_mps2[i, 0] - acc_mps2[j, 0], acc_mps2[i, 1] - acc_mps2[j, 1]
            pv = dx * dvx + dy * dvy  # dp . dv: negative while closing in
            pa = dx * dax + dy * day
            if pv < 0.0:
                min_ttc = min(min_ttc, -dist_sq / pv)
                dv_sq = dvx * dvx + dvy * dvy
                if dv_sq > eps:
                    min_q_v = min(min_q_v, -pv / dv_sq)
            da_sq = dax * dax + day * day
            if pa < 0.0 and da_sq > eps:
                min_q_a = min(min_q_a, -pa / da_sq)
        ttc[i] = min(ttc_max_s, min_ttc)
        srp[i] = np.exp(-min_q_v)
        drv[i] = np.exp(-min_q_a)
    return ttc, srp, drv, adjacency, dist, ci, cj


@njit(cache=True, nogil=True)
def _all_pairs(adjacency: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
    """Floyd-Warshall: (m, m) edge graph -> (m, m) shortest path lengths (inf: unreachable)."""
    m = adjacency.shape[0]
    d = np.full((m, m), np.inf)
    for i in range(m):
        d[i, i] = 0.0
        for j in range(m):
            if adjacency[i, j]:
                d[i, j] = distance_m[i, j]
    for k in range(m):
        for i in range(m):
            dik = d[i, k]
            if dik == np.inf:
                continue
            for j in range(m):
                via = dik + d[k, j]
                if via < d[i, j]:
                    d[i, j] = via
    return d


@njit(cache=True, nogil=True)
def _closeness_and_labels(paths: np.ndarray, n_total: int) -> tuple[np.ndarray, np.ndarray]:
    """nx.closeness_centrality (wf_improved) and component labels 0..C-1 ordered by each
    component's smallest vertex, from all-pairs lengths (m, m)."""
    m = paths.shape[0]
    closeness = np.zeros(m)
    first = np.full(m, -1)
    for i in range(m):
        others, total = -1.0, 0.0
        for j in range(m):
            if paths[i, j] < np.inf:
                others += 1.0
                total += paths[i, j]
                if first[i] < 0:
                    first[i] = j
        if total > 0.0:
            closeness[i] = (others / total) * (others / (n_total - 1))
    # A component's smallest vertex is met first, so its rank is given before its members'.
    rank = np.full(m, -1)
    labels = np.empty(m, dtype=np.int64)
    components = 0
    for i in range(m):
        if rank[first[i]] < 0:
            rank[first[i]] = components
            components += 1
        labels[i] = rank[first[i]]
    return closeness, labels


@njit(cache=True, nogil=True)
def _path_counts(paths: np.ndarray, limit: np.ndarray, tight: np.ndarray) -> np.ndarray:
    """sigma[s, t], the number of shortest s-t paths (within TIE_RTOL), by Brandes' rule:
    sigma[s, t] = sum of sigma[s, u] over last hops (u, t) that are tight edges on a
    shortest s-t path, t taken in order of distance from s."""
    m = paths.shape[0]
    sigma = np.zeros((m, m))
    for s in range(m):
        sigma[s, s] = 1.0
        order = np.argsort(paths[s])
        for idx in range(m):
            t = order[idx]
            if t == s or paths[s, t] == np.inf:
                continue
            total = 0.0
            for u in range(m):
                if tight[u, t] and (u == s or paths[s, u] + paths[u, t] <= limit[s, t]):
                    total += sigma[s, u]
            sigma[s, t] = total
    return sigma


@njit(cache=True, nogil=True)
def _betweenness(
    paths: np.ndarray, adjacency: np.ndarray, distance_m: np.ndarray, n_total: int
) -> np.ndarray:
    """Normalised shortest-path betweenness (nx, weight = distance) over (m, m) inputs.

    v lies on a shortest s-t path iff D[s,v] + D[v,t] == D[s,t] (within TIE_RTOL); its
    share of the s-t paths is sigma[s,v] sigma[v,t] / sigma[s,t]. When no two shortest
    paths tie (checked by counting last hops), every sigma is 1 and counting suffices.
    """
    m = paths.shape[0]
    between = np.zeros(m)
    if n_total <= 2 or m <= 2:
        return between
    limit = np.empty((m, m))  # -1 where unreachable: no path lies on it
    tight = np.zeros((m, m), dtype=np.bool_)
    pairs, hops = 0, 0
    for i in range(m):
        for j in range(m):
            finite = paths[i, j] < np.inf
            limit[i, j] = paths[i, j] * (1.0 + TIE_RTOL) if finite else -1.0
            if finite and i != j:
                pairs += 1
            if adjacency[i, j] and distance_m[i, j] <= limit[i, j]:
                tight[i, j] = True
                hops += 1  # the hop (s = i, t = j) itself
    count = np.zeros((m, m))
    for s in range(m):
        for v in range(m):
            if v == s or paths[s, v] == np.inf:
                continue
            for t in range(m):
                if t != s and t != v and paths[s, v] + paths[v, t] <= limit[s, t]:
                    count[v, t] += 1.0
                    if tight[v, t]:
                        hops += 1
    if hops == pairs:  # exactly one last hop per reachable pair: no ties
        for v in range(m):
            between[v] = count[v].sum()
    else:
        sigma = _path_counts(paths, limit, tight)
        for s in range(m):
            for v in range(m):
                if v == s or paths[s, v] == np.inf:
                    continue
                for t in range(m):
                    if t != s and t != v and paths[s, v] + paths[v, t] <= limit[s, t]:
                        between[v] += sigma[s, v] * sigma[v, t] / sigma[s, t]
    return between / ((n_total - 1) * (n_total - 2))


@njit(cache=True, nogil=True)
def graph_kernel(
    adjacency: np.ndarray, distance_m: np.ndarray, n_total: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m, m) graph of the non-isolated vehicles (of n_total in the frame) -> closeness,
    betweenness, component labels, each (m,)."""
    paths = _all_pairs(adjacency, distance_m)
    closeness, labels = _closeness_and_labels(paths, n_total)
    return closeness, _betweenness(paths, adjacency, distance_m, n_total), labels


def compile_kernels() -> None:
    """Compile (or load from the on-disk cache) every kernel: a first frame would
    otherwise take seconds. Called at service start and at image build."""
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 3.5]])
    _, _, _, adjacency, dist, _, _ = pairwise_kernel(pos, pos, pos, 50.0, 10.0, 1e-9)
    graph_kernel(adjacency, dist, 3)
