"""The scene model's forward in each runtime as the service configures it, interleaved.

    .venv/bin/python bench/runtimes.py [--model models/citf-default]
                                       [--samples data/cv/us101] [--scenes 1 4 16]
                                       [--repeats 40] [--profile]
                                       [--aoti CHECKPOINT] [--baseline DIR]

On S real frames of 30-40 vehicles (every target of each frame), in rounds of a block
of calls of each form (the first calls of a block untimed, so that one form's spinning
threads do not slow the next form's timed calls): TorchScript on one intra-op thread,
whole and in two parallel parts, and ONNX Runtime (the export's ``model.onnx``) on one
thread, on two (threads spinning between operators, the loader's setting, and
sleeping), and in two parts as the service runs it (``CITF_INFERENCE_PARTS=2``,
:mod:`citf_core.model.onnx_parallel`: frames on two single-thread sessions in parallel,
one frame on two threads). Frames side by side
are separate scenes, as the service's micro-batch of sessions. Prints the median ms of
each. The model must have been exported with ``--onnx``. ``--profile`` also prints ONNX
Runtime's time by operator type and by submodule for one frame on two threads. ``--aoti``
adds the checkpoint's model compiled ahead of time by AOTInductor (``torch.export`` then
``aoti_compile_and_package``, 2 min), on one thread.
``--baseline`` adds another export (say, the same checkpoint exported by the code before a
change: TorchScript and ONNX files carry their own graph), each of its forms timed beside
the same form of ``--model``.
"""

from __future__ import annotations

import argparse
import functools
import json
import random
import statistics
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scene import dense_frames  # the bench folder is not a package

from citf_core.model import load_exported
from citf_core.model.inputs import predict
from citf_core.model.onnx_program import ONNX_FILE, OnnxModel, session_options
from citf_core.model.prediction import PredictionTensors
from citf_core.runtime import flush_subnormals
from citf_core.sampling.shards import SampleTensors, load_all_splits
from citf_core.scene import SceneBatch, concat_scenes


def onnx_form(model_dir: Path, threads: int, spin: bool, history_steps: int) -> OnnxModel:
    """model.onnx in a session of ``threads`` intra-op threads, spinning or not."""
    import onnxruntime

    options = session_options(threads, spin)
    file = str(model_dir / ONNX_FILE)
    session = onnxruntime.InferenceSession(file, options, providers=["CPUExecutionProvider"])
    return OnnxModel(session, history_steps)


class AotiForm(torch.nn.Module):
    """A checkpoint's scene model compiled by AOTInductor, called as the other forms."""

    input_form = "scene"

    def __init__(self, checkpoint: Path, neighbors: int, out_dir: Path) -> None:
        from citf_core.model.checkpoint import load_checkpoint
        from citf_core.model.program import export_program

        super().__init__()
        model = load_checkpoint(checkpoint).model
        history: Any = model.history_steps
        self.history_steps = int(history)
        program = torch.export.load(str(export_program(model, out_dir, neighbors)))
        package = torch._inductor.aoti_compile_and_package(
            program, package_path=str(out_dir / "model-aoti.pt2")
        )
        self.runner = torch._inductor.aoti_load_package(package)

    def forward(self, *inputs: torch.Tensor) -> PredictionTensors:
        return PredictionTensors(*self.runner(*inputs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=Path("models/citf-default"))
    parser.add_argument("--samples", type=Path, default=Path("data/cv/us101"))
    parser.add_argument("--scenes", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--repeats", type=int, default=40)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--aoti", type=Path, metavar="CHECKPOINT")
    parser.add_argument("--baseline", type=Path, metavar="MODEL_DIR")
    args = parser.parse_args()
    torch.set_num_threads(1)  # the service's CITF_TORCH_THREADS
    flush_subnormals()
    samples = load_all_splits(args.samples)
    frames = dense_frames(samples)
    forms = runtime_forms(args.model)
    if args.baseline is not None:  # its files hold their own code: both run here
        after, before = forms, runtime_forms(args.baseline, sleeping=False)
        forms = {
            f"{side}{k}": group[k]
            for k in after
            for side, group in (("", after), ("before: ", before))
            if k in group
        }
    if args.aoti is not None:
        k = int(samples.tensors["agent_mask"].shape[1]) - 1
        forms["AOTInductor, 1 thread"] = AotiForm(args.aoti, k, Path(tempfile.mkdtemp()))
    print(f"{args.model}, {len(frames)} frames of 30-40 vehicles in {args.samples}\n")
    print_times(forms, samples, frames, args.scenes, args.repeats)
    if args.profile:
        onnx_model = forms["ONNX Runtime, 1 thread"]  # an OnnxModel: it knows its history
        _profile(args.model, samples.scene_batch(frames[0]), int(onnx_model.history_steps))


def runtime_forms(model_dir: Path, sleeping: bool = True) -> dict[str, torch.nn.Module]:
    """The exported model in each runtime and arrangement the service can run it in."""
    scripted = load_exported(model_dir)
    h = scripted.history_steps
    forms: dict[str, torch.nn.Module] = {
        "TorchScript, 1 thread": scripted.module,
        "TorchScript, 2 parts": scripted.split_rows(2).module,
        "ONNX Runtime, 1 thread": onnx_form(model_dir, 1, True, h),
        "ONNX Runtime, 2 threads spinning": onnx_form(model_dir, 2, True, h),
    }
    if sleeping:
        forms["ONNX Runtime, 2 threads sleeping"] = onnx_form(model_dir, 2, False, h)
    parts = load_exported(model_dir, runtime="onnx", threads=1).split_rows(2)
    forms["ONNX Runtime, 2 parts"] = parts.module
    return forms


def print_times(
    forms: dict[str, torch.nn.Module],
    samples: SampleTensors,
    frames: list[torch.Tensor],
    scenes: list[int],
    repeats: int,
) -> None:
    """A markdown table of each form's median ms on the first S frames side by side, for
    each S of ``scenes``, the forms timed in rounds (:func:`time_blocks`)."""
    print("| frames | targets | " + " | ".join(f"{k} ms" for k in forms) + " |")
    print("|---:|---:|" + "---:|" * len(forms))
    for count in scenes:
        batch = concat_scenes([samples.scene_batch(f) for f in frames[:count]])
        calls = {k: functools.partial(predict, m, batch) for k, m in forms.items()}
        with torch.no_grad():
            ms = time_blocks(calls, repeats)
        cells = " | ".join(f"{ms[k]:.2f}" for k in forms)
        print(f"| {count} | {batch.size} | {cells} |", flush=True)


def time_blocks(
    fns: dict[str, Callable[[], object]], repeats: int, block: int = 5, untimed: int = 2
) -> dict[str, float]:
    """Median ms of each callable over ``repeats`` timed calls, in rounds of ``untimed``
    calls then ``block`` timed calls of each in turn, the order shuffled each round
    (seeded): the VM's speed drifts within a round, and a fixed order would give one form
    always the same place in it."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    order = random.Random(0)
    for _ in range(max(1, repeats // block)):
        names = list(fns)
        order.shuffle(names)
        for name in names:
            fn = fns[name]
            for _ in range(untimed):
                fn()
            for _ in range(block):
                start = time.perf_counter()
                fn()
                times[name].append(1e3 * (time.perf_counter() - start))
    return {k: statistics.median(v) for k, v in times.items()}


def _profile(model_dir: Path, batch: SceneBatch, history_steps: int, runs: int = 50) -> None:
    """ONNX Runtime's own profile of ``runs`` forwards: share of the operators' time and
    calls per forward by operator type, and share of the time by submodule."""
    import os

    import onnxruntime

    options = session_options(2)
    options.enable_profiling = True
    options.profile_file_prefix = str(Path(tempfile.mkdtemp()) / "ort")
    file = str(model_dir / ONNX_FILE)
    session = onnxruntime.InferenceSession(file, options, providers=["CPUExecutionProvider"])
    form = OnnxModel(session, history_steps)
    with torch.no_grad():
        for _ in range(runs):
            predict(form, batch)
    trace = session.end_profiling()
    events = json.loads(Path(trace).read_text())
    os.remove(trace)
    modules = module_of_nodes(model_dir / ONNX_FILE)
    us: Counter[str] = Counter()
    calls: Counter[str] = Counter()
    by_module: Counter[str] = Counter()
    for e in events:
        if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
            us[e["args"]["op_name"]] += e["dur"]
            calls[e["args"]["op_name"]] += 1
            # a node ONNX Runtime fused is named after the first node it fused
            node = e["name"][: -len("_kernel_time")].removeprefix("fused ").split("/")[0]
            by_module[modules.get(node, "(made by ONNX Runtime)")] += e["dur"]
    total = sum(us.values())
    print(f"\nONNX Runtime, {batch.size} targets, 2 threads: {total / runs / 1e3:.2f} ms of "
          f"operators and {sum(calls.values()) / runs:.0f} calls per forward\n")  # fmt: skip
    print("| operator | share | calls per forward |\n|---|---:|---:|")
    for op, t in us.most_common(12):
        print(f"| {op} | {100 * t / total:.1f} % | {calls[op] / runs:.0f} |")
    print("\n| module | share |\n|---|---:|")
    for module, t in by_module.most_common():
        print(f"| {module} | {100 * t / total:.1f} % |")


def module_of_nodes(file: Path) -> dict[str, str]:
    """Each node of an exported graph -> the model's submodule whose forward it was traced
    in (the exporter's name scopes); code the model runs outside a submodule's forward
    (its own forward, a submodule's other methods) has none."""
    import onnx

    out = {}
    for node in onnx.load(str(file)).graph.node:
        meta = {p.key: p.value for p in node.metadata_props}
        scopes = json.loads(meta.get("pkg.torch.onnx.name_scopes", "[]").replace("'", '"'))
        top = ".".join(scopes[1].split(".")[:2]) if len(scopes) > 2 else ""  # model.NAME
        out[node.name] = top or "(outside any submodule's forward)"
    return out


if __name__ == "__main__":
    main()
