"""Two exported scene models, each on its own samples of the same frames, interleaved.

    .venv/bin/python bench/neighbours.py MODEL_A SAMPLES_A MODEL_B SAMPLES_B
                                         [--scenes 1 4 16] [--repeats 40]

For models whose windows differ in the neighbour table only (K nearest, or reaching down
the road: ``citf data samples --max-neighbors / --neighbor-ahead-scale``): the same real
frames of 30-40 vehicles (every target of each frame) cut by each model's samples, timed
in ONNX Runtime as the service runs it (two parts, ``CITF_INFERENCE_PARTS=2``) and on
one session of two spinning threads, in rounds (:func:`runtimes.time_blocks`). Prints
the median ms of each and B's ratio to A. Both models must have been exported with
``--onnx``; the two samples folders must hold the same frames.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from runtimes import onnx_form, time_blocks  # the bench folder is not a package
from scene import dense_frames

from citf_core.model import load_exported
from citf_core.model.inputs import predict
from citf_core.runtime import flush_subnormals
from citf_core.sampling.shards import load_all_splits
from citf_core.scene import SceneBatch, concat_scenes


def _batches(samples_dir: Path, counts: list[int]) -> tuple[list[SceneBatch], list[int]]:
    """The first S dense frames side by side for each S of ``counts``, and every dense
    frame's vehicle count (to check that two folders hold the same frames)."""
    samples = load_all_splits(samples_dir)
    frames = dense_frames(samples)
    batches = [concat_scenes([samples.scene_batch(f) for f in frames[:c]]) for c in counts]
    return batches, [int(f.numel()) for f in frames]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model_a", type=Path)
    parser.add_argument("samples_a", type=Path)
    parser.add_argument("model_b", type=Path)
    parser.add_argument("samples_b", type=Path)
    parser.add_argument("--scenes", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(1)  # the service's CITF_TORCH_THREADS
    flush_subnormals()
    runs = {}
    for name, model, samples in (
        ("A", args.model_a, args.samples_a),
        ("B", args.model_b, args.samples_b),
    ):
        batches, sizes = _batches(samples, args.scenes)
        h = load_exported(model).history_steps
        forms = {
            "2 parts": load_exported(model, runtime="onnx", threads=1).split_rows(2).module,
            "2 threads": onnx_form(model, 2, True, h),
        }
        runs[name] = (batches, sizes, forms)
    if runs["A"][1] != runs["B"][1]:
        raise SystemExit("the two samples folders hold different frames")
    print(f"A = {args.model_a} on {args.samples_a}, B = {args.model_b} on {args.samples_b}\n")
    print("| frames | targets | K A / B | A 2 parts ms | B 2 parts ms | B / A | A 2 threads ms "
          "| B 2 threads ms | B / A |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for i, count in enumerate(args.scenes):
        calls = {
            f"{n} {form}": functools.partial(predict, runs[n][2][form], runs[n][0][i])
            for form in ("2 parts", "2 threads")
            for n in ("A", "B")
        }
        with torch.no_grad():
            ms = time_blocks(calls, args.repeats)
        a, b = runs["A"][0][i], runs["B"][0][i]
        cells = []
        for form in ("2 parts", "2 threads"):
            x, y = ms[f"A {form}"], ms[f"B {form}"]
            cells += [f"{x:.2f}", f"{y:.2f}", f"{y / x:.2f}"]
        k = f"{a.neighbors.shape[1]} / {b.neighbors.shape[1]}"
        print(f"| {count} | {a.size} | {k} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
