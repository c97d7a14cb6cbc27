"""ONNX Runtime settings beside the service's session, on the shipped model, interleaved.

    .venv/bin/python bench/ort_settings.py [--model models/citf-default]
                                           [--samples data/cv/us101] [--scenes 1 4 16]
                                           [--repeats 20]

The service runs ``model.onnx`` on sessions of ``citf_core.model.onnx_program.
session_options``: operators one after the other, every graph optimisation, threads
spinning between operators. Beside that session, on one and on two intra-op threads,
this times the settings one might try instead: threads that stop spinning at the end of
each run (``session.force_spinning_stop``), subnormals flushed (``session.
set_denormal_as_zero``), no memory arena, independent branches of the graph on two
inter-op threads (``ORT_PARALLEL``), and the graph with its MatMuls, Gemms and LSTMs
quantised to int8 by ``onnxruntime.quantization.quantize_dynamic`` (weights int8,
activations quantised at run time: other numbers, printed as the largest change of a
mean position). Prints the median ms of each (``runtimes.print_times``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from runtimes import print_times  # the bench folder is not a package
from scene import dense_frames

from citf_core.model import load_exported
from citf_core.model.inputs import predict
from citf_core.model.onnx_program import ONNX_FILE, OnnxModel, session_options
from citf_core.runtime import flush_subnormals
from citf_core.sampling.shards import load_all_splits

Tweak = Callable[[Any], None]


def _config(key: str, value: str) -> Tweak:
    return lambda options: options.add_session_config_entry(key, value)


def _no_arena(options: Any) -> None:
    options.enable_cpu_mem_arena = False


def _parallel(options: Any) -> None:
    import onnxruntime

    options.execution_mode = onnxruntime.ExecutionMode.ORT_PARALLEL
    options.inter_op_num_threads = 2


def session(file: Path, threads: int, history: int, tweak: Tweak | None = None) -> OnnxModel:
    """``file`` on the service's options for ``threads`` intra-op threads, then ``tweak``."""
    import onnxruntime

    options = session_options(threads)
    if tweak is not None:
        tweak(options)
    run = onnxruntime.InferenceSession(str(file), options, providers=["CPUExecutionProvider"])
    return OnnxModel(run, history)


def quantized(file: Path, out_dir: Path) -> Path:
    """``file`` with int8 weights (``quantize_dynamic``). The exporter's recorded value
    shapes disagree with ONNX's shape inference on one dimension, so they are
    dropped first (ONNX Runtime infers them again)."""
    import onnx
    from onnxruntime.quantization import QuantType, quantize_dynamic

    graph = onnx.load(str(file))
    del graph.graph.value_info[:]
    plain, out = out_dir / "plain.onnx", out_dir / "int8.onnx"
    onnx.save(graph, str(plain))
    quantize_dynamic(str(plain), str(out), weight_type=QuantType.QInt8)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=Path("models/citf-default"))
    parser.add_argument("--samples", type=Path, default=Path("data/cv/us101"))
    parser.add_argument("--scenes", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    flush_subnormals()
    file = args.model / ONNX_FILE
    h = int(load_exported(args.model).history_steps)
    int8 = quantized(file, Path(tempfile.mkdtemp()))
    forms: dict[str, torch.nn.Module] = {}
    for threads in (1, 2):
        forms[f"service, {threads}t"] = session(file, threads, h)
        forms[f"stop spinning, {threads}t"] = session(
            file, threads, h, _config("session.force_spinning_stop", "1")
        )
        forms[f"subnormals 0, {threads}t"] = session(
            file, threads, h, _config("session.set_denormal_as_zero", "1")
        )
        forms[f"no arena, {threads}t"] = session(file, threads, h, _no_arena)
        forms[f"int8, {threads}t"] = session(int8, threads, h)
    forms["ORT_PARALLEL, 1t x 2"] = session(file, 1, h, _parallel)
    samples = load_all_splits(args.samples)
    frames = dense_frames(samples)
    batch = samples.scene_batch(frames[0])
    with torch.no_grad():
        exact = predict(forms["service, 1t"], batch).mu_m
        change = (predict(forms["int8, 1t"], batch).mu_m - exact).norm(dim=-1).max()
    print(f"{args.model}, {len(frames)} frames of 30-40 vehicles in {args.samples}")
    print(f"int8: mean positions move by up to {float(change):.3f} m on the first frame\n")
    print_times(forms, samples, frames, args.scenes, args.repeats)


if __name__ == "__main__":
    main()
