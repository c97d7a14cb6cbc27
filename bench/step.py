"""A session's step of one snapshot, in process: parse, plan, commit, the targets' inputs.

    .venv/bin/python -P bench/step.py [--model DIR] [--snapshots 400]

The benchmarks' 30-vehicle scene (``bench/_server.py``) at 10 Hz through one session of
the service's own classes, after a 3.1 s warm-up so that every vehicle has a full history:
``PredictRequest`` validation and conversion (what the event loop does), ``Session.plan``
(tracks, jump checks, resampling and, on a 5 Hz grid tick, the feature step),
``Session.commit`` and ``target_inputs`` (the scene the model reads). Prints the median ms
of each over the snapshots on a grid tick and between two ticks (between ticks the service
reuses the last forward pass, so it builds no inputs then; they are timed anyway). No
model runs. ``-P`` keeps bench/service.py from shadowing the ``service`` package.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from citf_core.model import load_exported
from citf_core.runtime import limit_blas_threads
from service.api.convert import snapshot_request
from service.api.schemas import PredictRequest
from service.session import SessionConfig
from service.session.inputs import target_inputs, wanted_targets
from service.session.session import Session

HZ, WARMUP_S = 10.0, 3.1
STAGES = ("parse", "plan", "commit", "inputs")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", type=Path, default=Path("models/citf-default"))
    p.add_argument("--snapshots", type=int, default=400)
    args = p.parse_args()
    sys.path.append(str(Path(__file__).resolve().parent))  # after the packages: service.py
    from _server import snapshot

    limit_blas_threads(1)  # as the service
    model = load_exported(args.model)
    session = Session(SessionConfig(model.sampler, model.features, scene=model.scene))
    dt = model.sampler.dt_s
    for f in range(round(WARMUP_S * HZ)):
        body = PredictRequest.model_validate(snapshot("s", f / HZ))
        session.apply(snapshot_request(body).snapshot)
    times: dict[tuple[str, bool], list[float]] = {(s, t): [] for s in STAGES for t in (True, False)}
    for f in range(round(WARMUP_S * HZ), round(WARMUP_S * HZ) + args.snapshots):
        t = f / HZ
        on_tick = abs(t / dt - round(t / dt)) < 1e-6
        sent = snapshot("s", t)
        stamps = [time.perf_counter()]
        request = snapshot_request(PredictRequest.model_validate(sent))
        stamps.append(time.perf_counter())
        step = session.plan(request.snapshot)
        stamps.append(time.perf_counter())
        session.commit(step)
        stamps.append(time.perf_counter())
        target_inputs(session, request.snapshot, wanted_targets(request.snapshot, None))
        stamps.append(time.perf_counter())
        for stage, a, b in zip(STAGES, stamps, stamps[1:], strict=False):
            times[stage, on_tick].append(1e3 * (b - a))
    print(f"{args.model}, {args.snapshots} snapshots of 30 vehicles at {HZ:g} Hz\n")
    print("| stage | on a tick ms | between ticks ms |\n|---|---:|---:|")
    for stage in (*STAGES, "all"):
        cells = []
        for tick in (True, False):
            if stage == "all":
                rows = np.sum([times[s, tick] for s in STAGES], axis=0)
            else:
                rows = np.array(times[stage, tick])
            cells.append(f"{statistics.median(rows.tolist()):.3f}")
        print(f"| {stage} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
