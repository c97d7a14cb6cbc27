"""The model's latency back to back against after a pause (what 10 Hz serving does).

    .venv/bin/python bench/idle.py [--model DIR] [--targets 30] [--pauses 0 50 100]
                                   [--repeats 40] [--samples DIR]

Times the exported model (plain TorchScript and split in 2 parts, one torch thread) on one
batch, each call after ``time.sleep(pause)``, and, as the reference in the same run, after
a pause spent busy-waiting in the calling thread instead. On a shared VM a sleeping pause
slows the next forward pass: the service's requests come after such pauses, the model
benchmark's do not.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch
from model import bench_inputs  # bench/ is on sys.path when run as a script

from citf_core.model import load_exported
from citf_core.runtime import flush_subnormals


def _spin(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def percentiles_ms(
    fn: Callable[[], object], wait: Callable[[], None], n: int
) -> tuple[float, float]:
    """p50 and p90 of ``fn()`` in ms, each call after ``wait()``."""
    times = []
    for _ in range(n):
        wait()
        start = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - start))
    times.sort()
    return statistics.median(times), times[int(0.9 * (n - 1))]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", type=Path, default=Path("models/citf-default"))
    p.add_argument("--targets", type=int, default=30)
    p.add_argument("--pauses", type=float, nargs="+", default=[0.0, 50.0, 100.0], help="ms")
    p.add_argument("--repeats", type=int, default=40)
    p.add_argument("--samples", type=Path, help="test windows instead of synthetic scenes")
    args = p.parse_args()
    torch.set_num_threads(1)
    flush_subnormals()  # as the service's inference thread (before the inter-op pool starts)
    model = load_exported(args.model)
    x = bench_inputs(args.targets, args.samples)
    runs = {"plain": model.module, "split 2": model.split_rows(2).module}
    print(f"{args.model}, {args.targets} targets, torch.set_num_threads(1), "
          f"{args.repeats} calls per cell, p50 / p90 ms\n")  # fmt: skip
    print("| pause ms | plain, sleeping | split 2, sleeping | plain, busy-waiting "
          "| split 2, busy-waiting |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|")
    with torch.inference_mode():
        for fn in runs.values():
            percentiles_ms(lambda f=fn: f(*x), lambda: None, 10)
        for pause in args.pauses:
            cells = []
            for waiter in (time.sleep, _spin):
                for fn in runs.values():
                    p50, p90 = percentiles_ms(
                        lambda f=fn: f(*x), lambda w=waiter, s=pause / 1e3: w(s), args.repeats
                    )
                    cells.append(f"{p50:.1f} / {p90:.1f}")
            print(f"| {pause:.0f} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
