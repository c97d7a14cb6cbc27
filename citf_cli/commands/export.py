"""``citf export``: a training checkpoint (or an untrained model) -> TorchScript + manifest.

    citf export CHECKPOINT --out models/NAME
    citf export --untrained [--kind citf|citf-scene|lstm|cv|ca] [--ablation A..F] --out models/NAME
    citf export --refresh-manifest --out models/NAME

``--untrained`` exports a freshly initialised model (seeded, identity normalisation): the
service's tests need an exported model before any training exists. Its manifest says so
(``training_summary.untrained``); its predictions are meaningless, except for the physics
baselines ``cv`` and ``ca``, which have nothing to train.

``--refresh-manifest`` rewrites the manifest of an exported model in today's format (file
hashes, output signature) without touching its model files; the model rebuilt from the old
manifest must reproduce ``model.ts``'s outputs, else it is refused.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_core.errors import one_line

KINDS = ("citf", "citf-scene", "lstm", "cv", "ca")


def register(subparsers: Any) -> None:
    """Add ``export`` to the top-level parser."""
    p = subparsers.add_parser(
        "export",
        help="export a checkpoint as TorchScript + manifest.json",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "checkpoint", type=Path, nargs="?", metavar="CHECKPOINT", help="torch.save checkpoint"
    )
    p.add_argument("--out", type=Path, required=True, help="output directory (models/NAME)")
    p.add_argument("--untrained", action="store_true", help="export a freshly initialised model")
    p.add_argument("--kind", default="citf", help=f"with --untrained: {', '.join(KINDS)}")
    p.add_argument(
        "--ablation", default="F", help="with --untrained --kind citf or citf-scene: Model A..F"
    )
    p.add_argument("--seed", type=int, default=0, help="with --untrained: initialisation seed")
    p.add_argument("--force", action="store_true", help="overwrite an existing exported model")
    p.add_argument(
        "--refresh-manifest",
        action="store_true",
        help="rewrite --out's manifest.json in today's format; the model files stay as they are",
    )
    p.add_argument(
        "--program", action="store_true", help="also write model.pt2 (torch.export), see docs"
    )
    p.add_argument(
        "--onnx", action="store_true", help="also write model.onnx (ONNX Runtime), see docs"
    )
    p.add_argument(
        "--cv-report",
        type=Path,
        help="a citf cv report (cv.json) of the model's recipe: its held-out metrics go into "
        "the manifest instead of the checkpoint's own validation",
    )
    p.set_defaults(handler=run)


def _untrained(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    import torch

    from citf_core.model import CITFConfig, build_model

    if args.kind not in KINDS:
        raise CliError(f"unknown --kind {args.kind!r}; choose from {', '.join(KINDS)}")
    try:
        config = (
            CITFConfig.ablation(args.ablation).to_dict()
            if args.kind in ("citf", "citf-scene")
            else None
        )
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    try:
        torch.manual_seed(args.seed)
    except (ValueError, RuntimeError) as exc:  # beyond 64 bits
        raise CliError(f"--seed {args.seed}: {one_line(exc)}") from exc
    summary = {"untrained": True, "seed": args.seed, "normalization": "identity"}
    return build_model(args.kind, config), summary


def _cross_validated(path: Path) -> dict[str, Any]:
    """The held-out part of a cv.json: per domain the metrics with intervals, the ratios
    to constant velocity and the points per horizon, and the recipe they judge (its name,
    and all of it: model, derived copies, stages) with the protocol's folds."""
    import json

    try:
        report = json.loads(path.read_text())
        domains = {
            name: {k: d[k] for k in ("metrics", "ratio_to_cv", "points_at_horizon", "windows")}
            for name, d in report["domains"].items()
        }
        recipe = report["recipe"]["name"]
        judged = {"recipe_spec": report["recipe"], "folds": report["protocol"]["folds"]}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise CliError(f"--cv-report {path}: not a citf cv report ({one_line(exc)})") from exc
    if not report.get("complete"):
        raise CliError(f"--cv-report {path}: covers only some folds; give a complete run")
    return {"cross_validated": {"recipe": recipe, **judged, "domains": domains}}


def _refresh(args: argparse.Namespace) -> int:
    """Handler of ``--refresh-manifest``: the manifest rewritten, the model checked by the
    loader afterwards."""
    from citf_core.model import load_exported
    from citf_core.model.export import refresh_manifest

    if args.untrained or args.checkpoint is not None or args.program or args.onnx or args.cv_report:
        raise CliError("--refresh-manifest takes only --out (the exported model directory)")
    try:
        refresh_manifest(args.out)
        loaded = load_exported(args.out)
    except ValueError as exc:
        raise CliError(f"cannot refresh {args.out}: {one_line(exc)}") from exc
    print(f"refreshed {args.out / 'manifest.json'} (version {loaded.version})")
    return 0


def run(args: argparse.Namespace) -> int:
    """Handler: build or load the model, export it, print where it went."""
    from citf_core.model import count_parameters, export_model, load_checkpoint

    if args.refresh_manifest:
        return _refresh(args)
    if args.untrained == (args.checkpoint is not None):
        raise CliError("give either CHECKPOINT or --untrained (exactly one)")
    if (args.out / "manifest.json").exists() and not args.force:
        raise CliError(f"{args.out} already holds an exported model (use --force to overwrite)")
    metrics: dict[str, Any] | None = None
    if args.untrained:
        model, summary = _untrained(args)
    else:
        try:
            ckpt = load_checkpoint(args.checkpoint)
        except ValueError as exc:
            raise CliError(str(exc)) from exc
        model, summary, metrics = ckpt.model, ckpt.training_summary, ckpt.metrics or None
    if args.cv_report is not None:
        metrics = _cross_validated(args.cv_report)
    try:
        out = export_model(
            model,
            args.out,
            training_summary=summary or None,
            metrics=metrics,
            program=args.program,
            onnx=args.onnx,
        )
    except (RuntimeError, ValueError) as exc:  # a graph torch.export or ONNX cannot take
        raise CliError(f"export failed: {one_line(exc)}") from exc
    print(f"exported {type(model).__name__} ({count_parameters(model):,} parameters) to {out}")
    return 0
