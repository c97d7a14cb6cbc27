"""Feature benchmark: time per frame of the incremental path, the batch path and NetworkX.

    .venv/bin/python bench/features.py [--frames 60] [--sizes 10 30 100]

Scenes are highway-like: N vehicles on 5 lanes (3.7 m) at a density of one vehicle per
~25 m of lane, moving at 20-30 m/s with noise, 5 Hz. The NetworkX reference builds the
graph of each frame and calls the NetworkX functions of FEATURES.md; its safety indices
use the same pairwise kernel as ours, so the comparison is of the graph part, which
dominates. All three run in the same process, one after the other, with BLAS limited to
one thread (see citf_core/runtime.py).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import networkx as nx
import numpy as np

from citf_core.features import FeatureConfig, IncrementalFeatures, compute_table_features
from citf_core.features.pairwise import pairwise_safety
from citf_core.runtime import limit_blas_threads

DT_S = 0.2


def highway_scene(n: int, frames: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """(F, N, 2) positions, velocities, accelerations of a 5-lane stream."""
    rng = np.random.default_rng(seed)
    lanes = rng.integers(0, 5, n)
    x0 = np.sort(rng.uniform(0, 25.0 * n / 5, n))
    speed = rng.uniform(20, 30, n)
    t = np.arange(frames)[:, None] * DT_S
    x = x0[None] + speed[None] * t + rng.normal(0, 0.3, (frames, n))
    y = 3.7 * lanes[None] + rng.normal(0, 0.2, (frames, n))
    pos = np.stack([x, y], axis=-1)
    vel = np.stack(
        [speed[None] + rng.normal(0, 0.5, (frames, n)), rng.normal(0, 0.2, (frames, n))], -1
    )
    acc = rng.normal(0, 0.5, (frames, n, 2))
    return pos, vel, acc


def networkx_frame(
    pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, config: FeatureConfig
) -> None:
    """One frame of the reference: numpy safety, then the NetworkX centralities."""
    n = pos.shape[0]
    safety = pairwise_safety(pos, vel, acc, config, list(range(n)), 0)
    g = nx.Graph()
    g.add_nodes_from(range(n))
    i, j = np.nonzero(np.triu(safety.adjacency))
    g.add_edges_from(
        (a, b, {"dist": safety.distance_m[a, b]})
        for a, b in zip(i.tolist(), j.tolist(), strict=True)
    )
    nx.closeness_centrality(g, distance="dist")
    nx.betweenness_centrality(g, weight="dist", normalized=True)
    nx.subgraph_centrality(g)
    lam = float(np.linalg.eigvalsh(nx.to_numpy_array(g, weight=None)).max())
    nx.katz_centrality_numpy(g, alpha=0.5 / max(lam, 1.0), beta=1.0, normalized=False)
    for comp in nx.connected_components(g):
        if len(comp) >= 3:
            nx.eigenvector_centrality_numpy(g.subgraph(comp))


def time_incremental(
    pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, config: FeatureConfig
) -> list[float]:
    state = IncrementalFeatures(config, DT_S)
    ids = list(range(pos.shape[1]))
    times = []
    for k in range(pos.shape[0]):
        start = time.perf_counter()
        state.step(k, ids, pos[k], vel[k], acc[k])
        times.append(time.perf_counter() - start)
    return times


def time_batch(pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, config: FeatureConfig) -> float:
    f, n = pos.shape[:2]
    frame = np.repeat(np.arange(f), n)
    ids = np.tile(np.arange(n), f)
    start = time.perf_counter()
    compute_table_features(
        frame, ids, pos.reshape(-1, 2), vel.reshape(-1, 2), acc.reshape(-1, 2), DT_S, config
    )
    return (time.perf_counter() - start) / f


def time_networkx(
    pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, config: FeatureConfig, frames: int
) -> float:
    start = time.perf_counter()
    for k in range(frames):
        networkx_frame(pos[k], vel[k], acc[k], config)
    return (time.perf_counter() - start) / frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100])
    args = parser.parse_args()
    limit_blas_threads(1)
    config = FeatureConfig()
    print(
        f"# {platform.processor() or platform.machine()}, python {platform.python_version()}, "
        f"numpy {np.__version__}, networkx {nx.__version__}, {args.frames} frames at {DT_S} s"
    )
    print(
        "| vehicles | edges/frame | incremental ms/frame (median) | batch ms/frame"
        " | networkx ms/frame | networkx / incremental |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for n in args.sizes:
        pos, vel, acc = highway_scene(n, args.frames)
        edges = np.mean(
            [
                pairwise_safety(p, v, a, config, list(range(n)), 0).adjacency.sum() / 2
                for p, v, a in zip(pos, vel, acc, strict=True)
            ]
        )
        time_incremental(pos[:5], vel[:5], acc[:5], config)  # warm-up
        inc = statistics.median(time_incremental(pos, vel, acc, config))
        batch = time_batch(pos, vel, acc, config)
        ref = time_networkx(pos, vel, acc, config, min(args.frames, 20))
        cells = [f"{n}", f"{edges:.0f}", f"{inc * 1e3:.3f}", f"{batch * 1e3:.3f}"]
        cells += [f"{ref * 1e3:.2f}", f"{ref / inc:.0f}x"]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
