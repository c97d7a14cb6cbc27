"""``citf evaluate``: metrics of a model (or the cv / ca / idm baselines) on data."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_core.data.formats import NATIVE_FORMATS
from citf_core.errors import one_line

FORMATS = ("samples", "table", *NATIVE_FORMATS)  # see citf_core.evaluation.data


def register(sub: Any) -> None:
    """Add the ``evaluate`` subcommand."""
    p = sub.add_parser(
        "evaluate",
        help="RMSE at 1-5 s, ADE/FDE, minADE/minFDE, NLL and maneuver accuracy of a model",
        description=(
            "Evaluate an exported model folder, a training checkpoint, or the physics baselines "
            "cv / ca / idm (lane following). Data is a samples folder (its --split), a "
            "canonical table, or a native source, cut into samples with the sampler and "
            "feature configuration the model was trained with. The predicted trajectory is "
            "the most probable mode by the model's own probabilities; only observed future "
            "points count."
        ),
    )
    p.add_argument("--model", required=True, help="models/NAME, RUN/best.pt, cv, ca or idm")
    p.add_argument("--data", type=Path, required=True, help="samples folder, table or source")
    p.add_argument("--format", default=None, help=f"one of {', '.join(FORMATS)} (default: guess)")
    p.add_argument("--split", default="test", help="split of a samples folder (default test)")
    p.add_argument("--stride", type=int, default=5, help="window stride for raw data")
    p.add_argument("--drop-frames", type=int, default=None, help="drop 3, 5 or 8 history frames")
    p.add_argument("--json", type=Path, required=True, help="where to write the metrics")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``citf evaluate``."""
    from citf_core.evaluation.data import load_eval_samples
    from citf_core.evaluation.run import evaluate_model, load_any_model, markdown_table, write_json
    from citf_core.runtime import limit_blas_threads
    from citf_core.sampling.missing import DROP_CHOICES

    if args.format is not None and args.format not in FORMATS:
        raise CliError(f"--format must be one of {', '.join(FORMATS)}, got {args.format!r}")
    if args.drop_frames is not None and args.drop_frames not in DROP_CHOICES:
        raise CliError(f"--drop-frames must be one of {DROP_CHOICES}, got {args.drop_frames}")
    if not args.data.exists():
        raise CliError(f"{args.data}: no such file or folder")
    if args.stride < 1:
        raise CliError(f"--stride must be at least 1, got {args.stride}")
    if args.json.is_dir() or not args.json.parent.is_dir():  # found after the whole run
        raise CliError(f"--json {args.json}: not a file in an existing folder")
    limit_blas_threads(1)
    try:
        model = load_any_model(args.model)
        samples, described = load_eval_samples(
            args.data, args.format, args.split, model.sampler, model.features, args.stride
        )
        result = evaluate_model(model, samples, args.drop_frames)
    except (ValueError, OSError, KeyError) as exc:
        raise CliError(one_line(exc)) from exc
    result = {"model": model.name, "data": {**described, "drop_frames": args.drop_frames}, **result}
    write_json(result, args.json)
    print(markdown_table(result))
    return 0
