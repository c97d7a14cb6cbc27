"""A slow, literal NetworkX implementation of FEATURES.md: the oracle of the feature tests.

Written from the spec alone (loops, dicts, one NetworkX call per centrality) so that it
shares no code with ``citf_core.features``.
"""

from __future__ import annotations

import math
from collections import defaultdict

import networkx as nx
import numpy as np

from citf_core.features import FEATURE_NAMES

Row = tuple[int, int, float, float, float, float, float, float]  # frame, id, x, y, vx, vy, ax, ay


def _pair_terms(pi: Row, pj: Row, eps: float) -> tuple[float, float, float, float]:
    dpx, dpy = pi[2] - pj[2], pi[3] - pj[3]
    dvx, dvy = pi[4] - pj[4], pi[5] - pj[5]
    dax, day = pi[6] - pj[6], pi[7] - pj[7]
    d = math.hypot(dpx, dpy)
    d_rate = (dpx * dvx + dpy * dvy) / d
    ttc = -d / d_rate if d_rate < 0 else math.inf
    dv2 = dvx * dvx + dvy * dvy
    q = 0.0 if dv2 <= eps else max(-(dvx * dpx + dvy * dpy) / dv2, 0.0)
    r = math.exp(-q) if q > 0 else 0.0
    da2 = dax * dax + day * day
    qd = 0.0 if da2 <= eps else -(dax * dpx + day * dpy) / da2
    rd = math.exp(-qd) if qd > 0 else 0.0
    return d, ttc, r, rd


def _eigenvector(g: nx.Graph) -> dict[int, float]:
    out = dict.fromkeys(g.nodes, 0.0)
    for comp in nx.connected_components(g):
        if len(comp) < 2:
            continue
        nodes = sorted(comp)
        a = nx.to_numpy_array(g.subgraph(nodes), nodelist=nodes, weight=None)
        _, vecs = np.linalg.eigh(a)
        v = vecs[:, -1] * np.sign(vecs[:, -1].sum())
        v = v / np.linalg.norm(v)
        out.update({n: abs(float(x)) for n, x in zip(nodes, v, strict=True)})
    return out


def _katz(g: nx.Graph) -> dict[int, float]:
    if g.number_of_nodes() <= 1:  # nx.katz_centrality_numpy fails on one node; x = beta
        return dict.fromkeys(g.nodes, 1.0)
    lam = 0.0
    if g.number_of_edges():
        lam = float(np.linalg.eigvalsh(nx.to_numpy_array(g, weight=None)).max())
    return nx.katz_centrality_numpy(g, alpha=0.5 / max(lam, 1.0), beta=1.0, normalized=False)


def _frame(rows: list[Row], cfg: dict[str, float]) -> dict[int, dict[str, float]]:
    g = nx.Graph()
    g.add_nodes_from(r[1] for r in rows)
    out = {}
    for i, ri in enumerate(rows):
        ttc, srp, drv, nb = cfg["ttc_max_s"], 0.0, 0.0, 0
        for j, rj in enumerate(rows):
            if i == j:
                continue
            d, t, r, rd = _pair_terms(ri, rj, cfg["eps"])
            if d == 0:
                raise ValueError(f"coincident {ri[1]} {rj[1]} frame {ri[0]}")
            if d <= cfg["graph_radius_m"]:
                nb += 1
                ttc, srp, drv = min(ttc, t), max(srp, r), max(drv, rd)
                g.add_edge(ri[1], rj[1], dist=d)
        out[ri[1]] = {"ttc": ttc, "srp": srp, "drv": drv, "nb": nb}
    cents = {
        "closeness": nx.closeness_centrality(g, distance="dist"),
        "eigenvector": _eigenvector(g),
        "betweenness": nx.betweenness_centrality(g, weight="dist", normalized=True),
        "power": nx.subgraph_centrality(g) if g.number_of_nodes() else {},
        "katz": _katz(g),
    }
    for vid, vals in out.items():
        vals.update({name: c[vid] for name, c in cents.items()})
    return out


def reference_features(
    rows: list[Row], dt_s: float, cfg: dict[str, float]
) -> dict[tuple[int, int], list[float]]:
    """{(frame, id): 23 features in FEATURE_NAMES order} for a list of table rows."""
    frames: dict[int, list[Row]] = defaultdict(list)
    for r in rows:
        frames[r[0]].append(r)
    per = {k: _frame(v, cfg) for k, v in frames.items()}
    w = math.floor(cfg["window_s"] / dt_s + 1e-9)
    star = cfg["ttc_star_s"]
    result = {}

    def cent(m: int, vid: int, name: str) -> float:
        if name != "degree":
            return per[m][vid][name]
        present = [n for n in range(m - w, m + 1) if n in per and vid in per[n]]
        return float(sum(per[n][vid]["nb"] for n in present))

    for k, vehicles in per.items():
        for vid, vals in vehicles.items():
            window = [per[m][vid] for m in range(k - w, k + 1) if m in per and vid in per[m]]
            tet = dt_s * sum(1 for x in window if x["ttc"] <= star)
            tit = dt_s * sum(star - x["ttc"] for x in window if x["ttc"] <= star)

            has1 = (k - 1) in per and vid in per[k - 1]
            has2 = has1 and (k - 2) in per and vid in per[k - 2]
            feats = {
                "ttc": vals["ttc"],
                "tet": tet,
                "tit": tit,
                "srp": vals["srp"],
                "drv": vals["drv"],
            }
            for name in ("degree", "closeness", "eigenvector", "betweenness", "power", "katz"):
                c0 = cent(k, vid, name)
                c1 = cent(k - 1, vid, name) if has1 else 0.0
                c2 = cent(k - 2, vid, name) if has2 else 0.0
                feats[f"bmi_{name}"] = abs(c0)
                feats[f"bti_{name}"] = abs((c0 - c1) / dt_s) if has1 else 0.0
                feats[f"bci_{name}"] = abs((c0 - 2 * c1 + c2) / dt_s**2) if has2 else 0.0
            result[(k, vid)] = [feats[n] for n in FEATURE_NAMES]
    return result
