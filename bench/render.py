"""Rendering an answer: 30 objects with all 9 paths against the k most probable.

    .venv/bin/python -P bench/render.py [--objects 30] [--repeats 200]

Times ``service.responses.build_objects`` (world-frame paths, JSON text of every point)
plus ``orjson.dumps`` of the objects, for ``max_paths`` = all, 1, 3 and 9, on random but
valid model outputs, interleaved round by round; prints the median and the answer's bytes.
``-P`` keeps bench/service.py from shadowing the ``service`` package.
"""

from __future__ import annotations

import argparse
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
        list(range(b)), None, np.zeros(b, bool), [], 100, 0.05,
        rng.normal(0, 1e3, (b, 2)), rng.uniform(-3, 3, b),
    )  # fmt: skip
    result = _outputs(b, rng)
    config = SessionConfig(SamplerConfig(), FeatureConfig())
    cases: dict[str, int | None] = {"all": None, "k=1": 1, "k=3": 3, "k=9": 9}

    def answer(k: int | None) -> bytes:
        return orjson.dumps(build_objects(inputs, result, set(), MODE_NAMES, config, k))

    times: dict[str, list[float]] = {c: [] for c in cases}
    for _ in range(args.repeats):
        for name, k in cases.items():
            start = time.perf_counter()
            answer(k)
            times[name].append(1e3 * (time.perf_counter() - start))
    print(f"| max_paths | render + dumps ms (median of {args.repeats}) | answer bytes |")
    print("|---|---:|---:|")
    for name, k in cases.items():
        print(f"| {name} | {statistics.median(times[name]):.2f} | {len(answer(k)):,} |")


if __name__ == "__main__":
    main()
