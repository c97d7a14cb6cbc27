"""``citf report``: docs/results.md and PNG figures from evaluation JSONs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_core.errors import one_line


def register(sub: Any) -> None:
    """Add the ``report`` subcommand."""
    p = sub.add_parser(
        "report",
        help="build docs/results.md and figures from evaluation JSONs",
        description=(
            "Read a report spec (JSON: sections, each with evaluation JSONs from `citf evaluate` "
            "and their labels; optionally a model and samples for example scenes) and write the "
            "results page with RMSE tables per horizon (the paper's NGSIM CITF and CS-LSTM rows "
            "as a reference, marked as measured on different data), RMSE figures, and example "
            "scenes with history, ground truth, the predicted modes and 1-sigma ellipses."
        ),
    )
    p.add_argument("--spec", type=Path, default=Path("docs/results.spec.json"))
    p.add_argument("--out", type=Path, default=Path("docs/results.md"))
    p.add_argument("--figures", type=Path, default=Path("docs/figures"))
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``citf report``."""
    from citf_core.reporting.build import build_report

    try:
        out = build_report(args.spec, args.out, args.figures)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        # the spec and its evaluation JSONs are user files: a wrong shape anywhere in them
        # (a list for an object, a string for a number) surfaces as one of these
        raise CliError(f"{type(exc).__name__}: {one_line(exc)}") from exc
    print(f"wrote {out}")
    return 0
