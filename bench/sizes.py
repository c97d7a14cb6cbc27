"""The scene model's forward at several sizes, as the service runs it, interleaved.

    .venv/bin/python bench/sizes.py [--variants "" decoder_dim=64 decoder_dim=48]
                                    [--ablation C] [--model models/citf-default]
                                    [--samples data/cv/us101] [--scenes 1 4 16]
                                    [--repeats 40]

For each variant (comma-separated CITFConfig fields with integer values, say
``decoder_layers=1`` or ``stream_dim=8,lean_rank=4``; "" is the default) an untrained
``citf-scene`` of the shipped ablation (every other size the default) is exported with
``model.onnx`` for the neighbour tables of ``--model``'s training data (its manifest's
sampler: the samples must have as many neighbours), and loaded as the service loads it:
ONNX Runtime in two single-thread parts (``CITF_INFERENCE_PARTS=2``) and in one session
of two threads. On S real frames of 30-40 vehicles (every target of each frame), the forms are
timed in rounds (``runtimes.print_times``); prints the median ms, the parameters and the
MFLOP of one forward. Weights do not change the cost, so untrained models measure it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from runtimes import print_times  # the bench folder is not a package
from scene import _scene_args, dense_frames

from citf_core.model import build_model, export_model, load_exported
from citf_core.model.config import CITFConfig
from citf_core.model.flops import forward_flops
from citf_core.runtime import flush_subnormals
from citf_core.sampling.shards import load_all_splits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--variants",
        nargs="+",
        type=_overrides,
        default=[{}, {"decoder_dim": 64}, {"decoder_dim": 48}],
    )
    parser.add_argument("--ablation", default="C")
    parser.add_argument("--model", type=Path, default=Path("models/citf-default"))
    parser.add_argument("--samples", type=Path, default=Path("data/cv/us101"))
    parser.add_argument("--scenes", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(1)  # the service's CITF_TORCH_THREADS
    flush_subnormals()
    samples = load_all_splits(args.samples)
    frames = dense_frames(samples)
    folder = Path(tempfile.mkdtemp())
    summary = json.loads((args.model / "manifest.json").read_text())["training_summary"]
    forms: dict[str, torch.nn.Module] = {}
    eager: dict[str, torch.nn.Module] = {}
    for i, variant in enumerate(args.variants):
        torch.manual_seed(0)
        name = ",".join(f"{k}={v}" for k, v in variant.items()) or "default"
        config = CITFConfig.ablation(args.ablation, **variant)
        eager[name] = build_model("citf-scene", config.to_dict()).eval()
        out = export_model(eager[name], folder / str(i), summary, onnx=True)
        forms[f"{name}, 2 parts"] = (
            load_exported(out, runtime="onnx", threads=1).split_rows(2).module
        )
        forms[f"{name}, 2 threads"] = load_exported(out, runtime="onnx", threads=2).module
    one = samples.scene_batch(frames[0])
    print(f"Model {args.ablation}, {len(frames)} frames of 30-40 vehicles in {args.samples}\n")
    print("| variant | parameters | MFLOP (first frame) |\n|---|---:|---:|")
    for name, model in eager.items():
        flops = forward_flops(model, _scene_args(one)).total / 1e6
        print(f"| {name} | {sum(p.numel() for p in model.parameters()):,} | {flops:.0f} |")
    print()
    print_times(forms, samples, frames, args.scenes, args.repeats)


def _overrides(variant: str) -> dict[str, int]:
    """A variant's fields: "a=1,b=2" gives {"a": 1, "b": 2}, the empty string none; an
    item that is not FIELD=INTEGER of CITFConfig is argparse's one-line error."""
    fields = {f.name for f in dataclasses.fields(CITFConfig)}
    out = {}
    for item in filter(None, variant.split(",")):
        key, _, value = (part.strip() for part in item.partition("="))
        if key not in fields or not value.lstrip("-").isdigit():
            raise argparse.ArgumentTypeError(f"{item!r} is not FIELD=INTEGER of CITFConfig")
        out[key] = int(value)
    return out


if __name__ == "__main__":
    main()
