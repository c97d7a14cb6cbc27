"""Scene-centric against target-centric CITF on the same real scenes, interleaved.

    .venv/bin/python bench/scene.py [--samples data/cv/us101] [--threads 2]
                                    [--scenes 1 4 16] [--repeats 30] [--profile]

For each count S, S real frames of the samples folder with 30-40 vehicles are batched
(every target of each frame: what one or S session ticks send), and the two models with
the same default sizes, scripted, run the same targets round by round: the scene-centric
one on the frames' SceneBatch, the paper's on the targets' windows. Both are untrained
(the architecture, not the weights, sets the cost; a trained model on real inputs runs
at the same speed). Latency is the median forward under the mode the service uses
(``ExportedModel.predict``), FLOPs from :func:`citf_core.model.flops.forward_flops`,
throughput is targets over the median. ``--profile`` prints the operator table of the
scene model on one frame.
"""

from __future__ import annotations

import argparse
import functools
import platform
import statistics
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model import matmul_peak_gflops  # the bench folder is not a package

from citf_core.batch import Batch
from citf_core.model import build_model, script_model
from citf_core.model.flops import forward_flops
from citf_core.model.inputs import predict
from citf_core.runtime import flush_subnormals
from citf_core.sampling.shards import SampleTensors, load_all_splits
from citf_core.scene import SceneBatch


def dense_frames(samples: SampleTensors, lo: int = 30, hi: int = 40) -> list[torch.Tensor]:
    """Target indices of every frame whose scene has lo..hi vehicles, one tensor each."""
    scene = samples.tensors["target_scene"]
    size = samples.scenes.size[scene]
    frames = []
    for s in torch.unique(scene[(size >= lo) & (size <= hi)]).tolist():
        frames.append(torch.nonzero(scene == s).flatten())
    return frames


def _time(fns: Mapping[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median ms of each callable, one call of each per round."""
    for fn in fns.values():
        for _ in range(5):
            fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(1e3 * (time.perf_counter() - start))
    return {k: statistics.median(v) for k, v in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=Path, default=Path("data/cv/us101"))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--scenes", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument(
        "--program", action="store_true", help="also TorchScript against torch.export and ONNX"
    )
    parser.add_argument(
        "--train", type=int, default=0, metavar="STEPS", help="also time STEPS training steps"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    flush_subnormals()
    samples = load_all_splits(args.samples)
    frames = dense_frames(samples)
    torch.manual_seed(0)
    eager = {"scene": build_model("citf-scene").eval(), "paper": build_model("citf").eval()}
    scripted = {k: script_model(m) for k, m in eager.items()}
    print(f"{platform.processor() or platform.machine()}, {torch.get_num_threads()} threads, "
          f"torch {torch.__version__}, matmul peak {matmul_peak_gflops():.0f} GFLOP/s; "
          f"{len(frames)} frames of 30-40 vehicles in {args.samples}\n")  # fmt: skip
    print("| frames | vehicles | targets | scene ms | paper ms | ratio | scene targets/s "
          "| paper targets/s | scene MFLOP | paper MFLOP |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for count in args.scenes:
        index = torch.cat(frames[:count])
        scene, windows = samples.scene_batch(index), samples.batch(index)
        with torch.no_grad():
            fns = {
                "scene": functools.partial(predict, scripted["scene"], scene),
                "paper": functools.partial(predict, scripted["paper"], windows),
            }
            ms = _time(fns, args.repeats)
        flops = {
            "scene": forward_flops(eager["scene"], _scene_args(scene)).total,
            "paper": forward_flops(eager["paper"], _window_args(windows)).total,
        }
        b = scene.size
        print(f"| {count} | {scene.vehicles} | {b} | {ms['scene']:.2f} | {ms['paper']:.2f} "
              f"| {ms['paper'] / ms['scene']:.2f} | {b / ms['scene'] * 1e3:,.0f} "
              f"| {b / ms['paper'] * 1e3:,.0f} | {flops['scene'] / 1e6:.0f} "
              f"| {flops['paper'] / 1e6:.0f} |")  # fmt: skip
    if args.program:
        _programs(eager, samples, frames, args)
    if args.train:
        _training(samples, args.train)
    if args.profile:
        _profile(scripted["scene"], samples.scene_batch(frames[0]))


def _programs(
    eager: dict[str, torch.nn.Module],
    samples: SampleTensors,
    frames: list[torch.Tensor],
    args: argparse.Namespace,
) -> None:
    """Both models exported both ways, loaded as the service would, timed interleaved."""
    import tempfile

    from citf_core.model import export_model, load_exported

    folder = Path(tempfile.mkdtemp())
    loaded = {}
    for kind, model in eager.items():
        scene = kind == "scene"  # ONNX export takes the scene-centric form only
        out = export_model(model, folder / kind, program=True, onnx=scene)
        for runtime in ("torchscript", "export", "onnx") if scene else ("torchscript", "export"):
            loaded[f"{kind} {runtime}"] = load_exported(out, runtime=runtime)
    print("\n| frames | targets | " + " | ".join(f"{k} ms" for k in loaded) + " |")
    print("|---:|---:|" + "---:|" * len(loaded))
    for count in args.scenes:
        index = torch.cat(frames[:count])
        batches: dict[str, Batch | SceneBatch] = {
            "scene": samples.scene_batch(index),
            "paper": samples.batch(index),
        }
        fns = {
            name: functools.partial(m.predict, batches[name.split()[0]])
            for name, m in loaded.items()
        }
        ms = _time(fns, args.repeats)
        cells = " | ".join(f"{ms[k]:.2f}" for k in loaded)
        print(f"| {count} | {batches['scene'].size} | {cells} |")


def _training(samples: SampleTensors, steps: int, batch_size: int = 64) -> None:
    """Training steps (forward, multi-task loss, backward, Adam) of both models on the
    same batches of 64 targets in scene order (as the trainer draws them), interleaved."""
    from citf_core.training.loss import MultiTaskLoss

    order = samples.scene_order(torch.Generator().manual_seed(0))
    index = [order[i * batch_size : (i + 1) * batch_size] for i in range(steps)]
    models = {"scene": build_model("citf-scene"), "paper": build_model("citf")}
    losses = {k: MultiTaskLoss(3.0) for k in models}
    opts = {
        k: torch.optim.Adam([*m.parameters(), *losses[k].parameters()], lr=1e-4)
        for k, m in models.items()
    }
    seconds = dict.fromkeys(models, 0.0)
    for i, idx in enumerate(index):
        for k, m in models.items():
            batch = samples.batch_for(idx, k == "scene")
            start = time.perf_counter()
            loss, _ = losses[k](predict(m, batch), batch)
            opts[k].zero_grad()
            loss.backward()
            opts[k].step()
            if i >= 3:  # the first steps allocate
                seconds[k] += time.perf_counter() - start
    timed = steps - 3
    print(f"\nTraining, {timed} steps of {batch_size} targets each (after 3 untimed):\n")
    print("| model | steps/s | targets/s |\n|---|---:|---:|")
    for k, s in seconds.items():
        print(f"| {k} | {timed / s:.2f} | {timed * batch_size / s:,.0f} |")


def _scene_args(b: object) -> list[torch.Tensor]:
    names = ("kinematics", "safety", "behaviour", "history_mask", "vehicle_heading_rad",
             "neighbors", "targets")  # fmt: skip
    return [getattr(b, n) for n in names]


def _window_args(b: object) -> list[torch.Tensor]:
    names = ("kinematics", "safety", "behaviour", "agent_mask", "history_mask")
    return [getattr(b, n) for n in names]


def _profile(model: torch.nn.Module, batch: object) -> None:
    from torch.profiler import profile

    with torch.no_grad():
        for _ in range(10):
            predict(model, batch)  # type: ignore[arg-type]
        with profile() as prof:
            for _ in range(20):
                predict(model, batch)  # type: ignore[arg-type]
    print("\nOperators of one scene forward (20 forwards profiled):\n")
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))


if __name__ == "__main__":
    main()
