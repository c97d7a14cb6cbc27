"""Model benchmark: latency per batch for eager and TorchScript, FLOPs, achieved GFLOP/s.

    .venv/bin/python bench/model.py [--threads 2] [--agents 9] [--sizes 1 8 32 128]
                                    [--kind citf] [--ablation F] [--repeats 30] [--parts 2]
                                    [--compare EXPORT_DIR [--samples DIR]]

Each batch is B targets with N agent slots (target + N-1 neighbours, all real) and 16
history steps, as the service sends it. Latency is the median of ``--repeats`` timed
forwards after warm-up, under ``torch.inference_mode()`` as the service runs them. FLOPs
come from :func:`citf_core.model.flops.forward_flops` (``torch.utils.flop_counter`` plus the
analytic count of LSTM/GRU and attention, which it misses). The float32 matrix-product
peak is measured in the same run, with the same thread count (best of 10 1024^3 products).
"TS split" is the scripted model on ``--parts`` row chunks of the batch as parallel
TorchScript fork tasks (``citf_core.model.parallel``, what the service runs by default);
the inter-op pool has ``torch.get_num_interop_threads()`` threads.

``--compare DIR`` instead times an exported model (its ``model.ts``, scripted by whatever
code exported it, e.g. ``git show REV:models/citf-default/model.ts``) against the same
weights scripted by this checkout's code, interleaved round by round on the same batches:
an A/B of a code change that the VM's run-to-run drift cannot fake. With ``--samples``
the batches are the first B test windows of a sample directory instead of synthetic
scenes. Subnormal floats are flushed to zero, as the service's inference thread does: a
trained model on the synthetic scenes' random features runs into subnormals, which real
windows do not.
"""

from __future__ import annotations

import argparse
import functools
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

from citf_core.model import (
    CITFConfig,
    build_model,
    count_parameters,
    load_exported,
    rebuild_model,
    script_model,
)
from citf_core.model.flops import forward_flops
from citf_core.model.parallel import row_split
from citf_core.runtime import flush_subnormals
from citf_core.sampling.shards import load_split

Inputs = tuple[torch.Tensor, ...]


def scene_inputs(batch: int, agents: int, seed: int = 0) -> Inputs:
    """Raw Batch tensors of highway-like scenes: neighbours within ~40 m, 20-30 m/s."""
    g = torch.Generator().manual_seed(seed)
    b, n, h = batch, agents, 16
    t = (torch.arange(h, dtype=torch.float32) - (h - 1)) * 0.2
    start = torch.randn(b, n, 1, 2, generator=g) * torch.tensor([20.0, 4.0])
    start[:, 0] = 0.0
    vel = torch.tensor([25.0, 0.0]) + torch.randn(b, n, 1, 2, generator=g)
    xy = start + vel * t[None, None, :, None]
    kin = torch.cat([xy, vel.expand(-1, -1, h, -1), torch.zeros(b, n, h, 2)], dim=-1)
    safety = torch.rand(b, n, h, 5, generator=g) * torch.tensor([10.0, 3.0, 9.0, 1.0, 1.0])
    behaviour = torch.rand(b, n, h, 18, generator=g) * 5.0
    masks = torch.ones(b, n, dtype=torch.bool), torch.ones(b, n, h, dtype=torch.bool)
    return kin, safety, behaviour, *masks


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 10) -> float:
    """Median wall time of ``fn()`` in milliseconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def matmul_peak_gflops(size: int = 1024) -> float:
    """Best of 10 float32 size^3 matrix products, GFLOP/s."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    best = min(median_ms(lambda: a @ b, repeats=1, warmup=1 if i == 0 else 0) for i in range(10))
    return 2 * size**3 / (best * 1e-3) / 1e9


def _load_pair(export_dir: Path) -> tuple[torch.jit.ScriptModule, torch.jit.ScriptModule]:
    """(the export's scripted model, its weights scripted by this checkout's code)."""
    exported = load_exported(export_dir)
    m = exported.manifest
    current = rebuild_model(m["model_kind"], m["model_config"], m.get("normalization"))
    current.load_state_dict(exported.module.state_dict())
    return exported.module, script_model(current.eval())


def _interleaved_ms(
    models: dict[str, Callable[[], object]], repeats: int
) -> dict[str, list[float]]:
    """Wall times of each model, one call of each per round, ``repeats`` rounds."""
    for fn in models.values():
        median_ms(fn, repeats=1, warmup=5)
    times: dict[str, list[float]] = {k: [] for k in models}
    for _ in range(repeats):
        for name, fn in models.items():
            start = time.perf_counter()
            fn()
            times[name].append(1e3 * (time.perf_counter() - start))
    return times


def bench_inputs(b: int, samples: Path | None) -> Inputs:
    """B synthetic scenes, or the first B test windows of a sample directory."""
    if samples is None:
        return scene_inputs(b, 9)
    batch = load_split(samples, "test").batch(slice(0, b))
    return batch.kinematics, batch.safety, batch.behaviour, batch.agent_mask, batch.history_mask


def compare(
    export_dir: Path, sizes: list[int], repeats: int, parts: int, samples: Path | None
) -> None:
    """Reference export against this code with its weights: medians and the median of the
    per-round ratio (this code / reference), plain and split."""
    reference, current = _load_pair(export_dir)
    source = f"test windows of {samples}" if samples else "synthetic scenes"
    print(f"A/B: {export_dir}/model.ts against this checkout's code, same weights, "
          f"{repeats} interleaved rounds, {source}\n")  # fmt: skip
    print("| targets | max abs diff | ref ms | this ms | ratio | ref split ms "
          "| this split ms | split ratio |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    pairs = (("ref", "this"), ("ref split", "this split"))
    with torch.inference_mode():
        for b in sizes:
            x = bench_inputs(b, samples)
            outs = zip(reference(*x), current(*x), strict=True)
            diff = max(float((p - q).abs().max()) for p, q in outs)
            named = {"ref": reference, "this": current}
            named.update({f"{k} split": row_split(m, parts) for k, m in list(named.items())})
            t = _interleaved_ms({k: functools.partial(m, *x) for k, m in named.items()}, repeats)
            med = {k: statistics.median(v) for k, v in t.items()}
            ratio = [
                statistics.median(n / r for r, n in zip(t[a], t[c], strict=True)) for a, c in pairs
            ]
            print(
                f"| {b} | {diff:.1e} | {med['ref']:.2f} | {med['this']:.2f} | {ratio[0]:.3f} "
                f"| {med['ref split']:.2f} | {med['this split']:.2f} | {ratio[1]:.3f} |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--agents", type=int, default=9)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 32, 128])
    parser.add_argument("--kind", default="citf", help="citf, lstm, cv or ca")
    parser.add_argument("--ablation", default="F", help="paper Model A..F (citf only)")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--parts", type=int, default=2, help="row chunks for 'TS split'")
    parser.add_argument("--compare", metavar="EXPORT_DIR", help="A/B against an export")
    parser.add_argument("--samples", type=Path, help="--compare on these test windows")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    flush_subnormals()  # as the service's inference thread (before the inter-op pool starts)
    torch.manual_seed(0)
    if args.compare:
        compare(Path(args.compare), args.sizes, args.repeats, args.parts, args.samples)
        return
    config = CITFConfig.ablation(args.ablation).to_dict() if args.kind == "citf" else None
    model = build_model(args.kind, config).eval()
    scripted = script_model(model)
    split = row_split(scripted, args.parts)
    peak = matmul_peak_gflops()
    print(
        f"{args.kind} (Model {args.ablation}), {count_parameters(model):,} parameters; "
        f"torch {torch.__version__}, torch.set_num_threads({args.threads}), "
        f"{platform.processor() or platform.machine()}, N = {args.agents} agents, H = 16, "
        f"TS split = {args.parts} parts on {torch.get_num_interop_threads()} inter-op threads"
    )
    print(f"float32 1024^3 matmul peak: {peak:.0f} GFLOP/s\n")
    print(
        "| targets | eager ms | TS ms | TS split ms | TS ms/target | MFLOP/target "
        "| TS GFLOP/s | % of peak |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    with torch.inference_mode():
        for b in args.sizes:
            inputs = scene_inputs(b, args.agents)
            flops = forward_flops(model, inputs).total
            eager = median_ms(functools.partial(model, *inputs), args.repeats)
            ts = median_ms(functools.partial(scripted, *inputs), args.repeats)
            ts_split = median_ms(functools.partial(split, *inputs), args.repeats)
            rate = flops / (ts * 1e-3) / 1e9
            print(
                f"| {b} | {eager:.2f} | {ts:.2f} | {ts_split:.2f} | {ts / b:.3f} "
                f"| {flops / b / 1e6:.2f} "
                f"| {rate:.1f} | {100 * rate / peak:.1f} |"
            )


if __name__ == "__main__":
    main()
