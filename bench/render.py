"""Rendering an answer: 30 objects with all 9 paths against the k most probable, gzipped.

    .venv/bin/python -P bench/render.py [--objects 30] [--repeats 200]

Times ``service.responses.build_objects`` (world-frame paths, JSON text of every point)
plus ``orjson.dumps`` of the objects, for ``max_paths`` = all, 1, 3 and 9, on random but
valid model outputs, and the gzip of each answer at levels 1 and 9 (the service's
``GZIP_LEVEL`` and Starlette's default), interleaved round by round; prints the medians and
the bytes on the wire.
``-P`` keeps bench/service.py from shadowing the ``service`` package.
"""

from __future__ import annotations

import argparse
import gzip
import statistics
import time

import numpy as np
import orjson

from citf_core.features import FeatureConfig
from citf_core.model.prediction import MODE_NAMES
from citf_core.sampling import SamplerConfig
from service.inference import InferenceResult
from service.path_json import compile_renderer
from service.responses import build_objects
from service.session import SessionConfig, TargetInputs


def _outputs(b: int, rng: np.random.Generator) -> InferenceResult:
    m, f = len(MODE_NAMES), 25
    mu = np.cumsum(rng.normal(5.0, 0.5, (b, m, f, 2)), axis=2).astype(np.float32)
    prob = rng.dirichlet(np.ones(m), b).astype(np.float32)
    three = rng.dirichlet(np.ones(3), b).astype(np.float32)
    arrays = {
        "mu_m": mu,
        "sigma_m": rng.uniform(0.2, 3.0, (b, m, f, 2)).astype(np.float32),
        "rho": rng.uniform(-0.5, 0.5, (b, m, f)).astype(np.float32),
        "mode_prob": prob,
        "lateral_prob": three,
        "longitudinal_prob": three.copy(),
    }
    return InferenceResult(arrays, 0.0, 0.0, b)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    compile_renderer()
    rng = np.random.default_rng(0)
    b = args.objects
    inputs = TargetInputs(
        ids=list(range(b)),
        inputs=None,
        interpolated=np.zeros(b, bool),
        pending=[],
        tick=100,
        offset_s=0.05,
        origin_xy_m=rng.normal(0, 1e3, (b, 2)),
        heading_rad=rng.uniform(-3, 3, b),
    )
    result = _outputs(b, rng)
    config = SessionConfig(SamplerConfig(), FeatureConfig())
    cases: dict[str, int | None] = {"all": None, "k=1": 1, "k=3": 3, "k=9": 9}

    def answer(k: int | None) -> bytes:
        return orjson.dumps(build_objects(inputs, result, set(), MODE_NAMES, config, k))

    levels = (1, 9)
    times: dict[tuple[str, int], list[float]] = {(c, z): [] for c in cases for z in (0, *levels)}
    for _ in range(args.repeats):
        for name, k in cases.items():
            start = time.perf_counter()
            body = answer(k)
            times[name, 0].append(1e3 * (time.perf_counter() - start))
            for level in levels:
                start = time.perf_counter()
                gzip.compress(body, compresslevel=level)
                times[name, level].append(1e3 * (time.perf_counter() - start))
    print(f"medians of {args.repeats} rounds")
    print("| max_paths | render + dumps ms | answer bytes | gzip 1 ms | gzip 1 bytes |"
          " gzip 9 ms | gzip 9 bytes |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, k in cases.items():
        body = answer(k)
        cells = [f"{statistics.median(times[name, 0]):.2f}", f"{len(body):,}"]
        for level in levels:
            size = len(gzip.compress(body, compresslevel=level))
            cells += [f"{statistics.median(times[name, level]):.2f}", f"{size:,}"]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
