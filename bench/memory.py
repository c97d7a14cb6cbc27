"""Memory of a session's state and of one tick's model inputs, per vehicle.

    .venv/bin/python -P bench/memory.py [--vehicles 10 30 100 200] [--seconds 10]

A session is fed a highway scene of V vehicles at 10 Hz for ``--seconds`` (past the 3 s
history, so every buffer is full) and its retained size is measured with ``tracemalloc``
(the bytes it allocated that are still alive). The model inputs of one tick for all V
targets are measured as array bytes, as windows (target-centric CITF) and as one scene
(scene-centric CITF). Sessions hold at most ``CITF_MAX_VEHICLES`` vehicles and the store
``CITF_MAX_SESSIONS`` sessions, which bounds the total. ``-P`` keeps bench/service.py
from shadowing the ``service`` package.
"""

from __future__ import annotations

import argparse
import gc
import tracemalloc
from dataclasses import fields

import numpy as np

from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig
from service.session import Observation, Session, SessionConfig, Snapshot
from service.session.inputs import target_inputs


def _snapshot(v: int, t: float) -> Snapshot:
    lanes = np.arange(v) % 5
    speed = 20.0 + lanes  # one speed per lane: nobody catches up
    cars = tuple(
        Observation(i, 12.0 * (i // 5) + speed[i] * t, 3.6 * lanes[i], speed[i], 0.0)
        for i in range(v)
    )
    return Snapshot(t, cars)


def _array_bytes(obj: object) -> int:
    return sum(getattr(obj, f.name).nbytes for f in fields(obj))  # type: ignore[arg-type]


def measure(v: int, seconds: float) -> dict[str, float]:
    """KiB retained by a session of v vehicles, and of one tick's inputs of each form."""
    config = SessionConfig(SamplerConfig(), FeatureConfig(), max_vehicles=max(v, 1))
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    session = Session(config)
    last = None
    for k in range(int(seconds * 10) + 1):
        last = _snapshot(v, k / 10)
        session.apply(last)
    gc.collect()
    retained = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    assert last is not None
    out = {"session_kib": retained / 1024}
    for form, scene in (("windows", False), ("scene", True)):
        session.config = SessionConfig(config.sampler, config.features, max_vehicles=v, scene=scene)
        inputs = target_inputs(session, last, None).inputs
        out[f"{form}_kib"] = _array_bytes(inputs) / 1024 if inputs is not None else 0.0
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", type=int, nargs="+", default=[10, 30, 100, 200])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    measure(5, 4.0)  # one-time allocations (compiled kernels, caches) are not a session's
    print("| vehicles | session KiB | KiB per vehicle | windows inputs KiB | scene inputs KiB |")
    print("|---:|---:|---:|---:|---:|")
    for v in args.vehicles:
        m = measure(v, args.seconds)
        print(f"| {v} | {m['session_kib']:,.0f} | {m['session_kib'] / v:.1f} "
              f"| {m['windows_kib']:,.0f} | {m['scene_kib']:,.0f} |")  # fmt: skip


if __name__ == "__main__":
    main()
