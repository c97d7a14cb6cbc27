"""``citf cv``: cross-validated evaluation of a recipe, folds by recording group."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_core.errors import one_line


def register(sub: Any) -> None:
    """Add the ``cv`` subcommand."""
    p = sub.add_parser(
        "cv",
        help="cross-validate a recipe (k folds by recording group, bootstrap intervals)",
        description=(
            "Split every domain of the protocol (highway, urban) into k folds of neighbouring "
            "recording groups; train the recipe once per fold on the other folds (holding one "
            "out to choose the checkpoint when it selects 'best') and score it on its fold. "
            "The report gives per domain RMSE at 1-5 s, ADE/FDE, minADE/minFDE, NLL and "
            "maneuver accuracy, the points at each horizon, intervals from a bootstrap over "
            "recordings, and ratios to constant velocity on the same windows. Resumable: "
            "folds with a result are not run again."
        ),
    )
    p.add_argument("--protocol", type=Path, required=True, help="protocol JSON (domains, folds)")
    p.add_argument(
        "--recipe",
        help="recipe JSON, cv / ca / idm, an exported model, or a cv run folder (its fold "
        "models scored again, each on its own fold)",
    )
    p.add_argument("--out", type=Path, help="run folder (cv.json is written there)")
    p.add_argument(
        "--compare",
        nargs=2,
        type=Path,
        metavar=("RUN_A", "RUN_B"),
        help="instead of running: A's metrics over B's on the same windows, paired "
        "intervals (two runs of this protocol: all folds, or the --run-folds both scored); "
        "--out names a JSON file then",
    )
    p.add_argument(
        "--selection",
        type=Path,
        metavar="RUN",
        help="instead of running: RUN's fold models scored again with the path of other "
        "rules (most probable, the maneuver that happened, the mixture mean, the nearest), "
        "over CV with paired intervals (all folds or --run-folds); --out names a JSON file",
    )
    p.add_argument("--folds", type=int, default=None, help="k (default: the protocol's)")
    p.add_argument(
        "--run-folds",
        default=None,
        help="comma-separated test folds to run, or to compare (screening)",
    )
    p.add_argument(
        "--final",
        action="store_true",
        help="instead of scoring: train the recipe on all folds into OUT/final (shared "
        "stages reused from a cross-validation in OUT) and print its last checkpoint",
    )
    p.add_argument(
        "--rescore",
        action="store_true",
        help="score the folds' finished checkpoints again (after metrics were added); "
        "stages marked done are not trained again",
    )
    p.add_argument(
        "--drop-frames",
        type=int,
        default=0,
        metavar="K",
        help="score on windows whose history lost frames t-8 ... t-(7+K), refilled "
        "(the paper's missing-data sets: 3, 5 or 8), CV on the same windows",
    )
    p.add_argument("--jobs", type=int, default=1, help="folds trained at once (processes)")
    p.add_argument("--threads", type=int, default=1, help="torch threads per fold process")
    p.set_defaults(handler=run)


def _fold_list(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise CliError(f"--run-folds must be comma-separated integers, got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    """Handler of ``citf cv``."""
    from citf_core.crossval import Protocol, Recipe, run_cv
    from citf_core.crossval.report import markdown_summary
    from citf_core.runtime import limit_blas_threads
    from citf_core.sampling.missing import DROP_CHOICES

    if args.compare is not None:
        return _compare(args)
    if args.selection is not None:
        return _selection(args)
    if args.recipe is None or args.out is None:
        raise CliError("give --recipe and --out (or --compare RUN_A RUN_B)")
    if args.jobs < 1 or args.threads < 1:
        raise CliError(f"--jobs and --threads must be at least 1, got {args.jobs}, {args.threads}")
    if not args.protocol.is_file():
        raise CliError(f"--protocol {args.protocol}: no such file")
    if args.drop_frames and args.drop_frames not in DROP_CHOICES:
        raise CliError(f"--drop-frames must be one of {DROP_CHOICES}, got {args.drop_frames}")
    folds = _fold_list(args.run_folds)
    if args.out.exists() and not args.out.is_dir():
        raise CliError(f"--out {args.out} is a file")
    limit_blas_threads(args.threads)
    if args.final:
        return _final(args)
    try:
        protocol = Protocol.from_file(args.protocol, folds=args.folds)
        recipe = Recipe.from_spec(args.recipe)
        report = run_cv(
            protocol,
            recipe,
            args.out,
            folds,
            args.jobs,
            args.threads,
            rescore=args.rescore,
            drop_frames=args.drop_frames,
        )
    except (ValueError, TypeError, KeyError) as exc:
        raise CliError(one_line(exc)) from exc
    print(markdown_summary(report))
    print(f"wrote {args.out / 'cv.json'}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    """``citf cv --compare A B``: the paired ratio report, printed and written to --out."""
    from citf_core.crossval import Protocol
    from citf_core.crossval.compare import compare_runs, markdown_comparison

    if args.recipe is not None:
        raise CliError("--compare reads two finished runs: give no --recipe")
    if not args.protocol.is_file():
        raise CliError(f"--protocol {args.protocol}: no such file")
    for run in args.compare:
        if not run.is_dir():
            raise CliError(f"--compare {run}: no such run folder")
    try:
        protocol = Protocol.from_file(args.protocol, folds=args.folds)
        run_a, run_b = args.compare
        report = compare_runs(protocol, run_a, run_b, folds=_fold_list(args.run_folds))
    except (ValueError, TypeError, KeyError) as exc:
        raise CliError(one_line(exc)) from exc
    return _emit(markdown_comparison(report), report, args.out)


def _emit(text: str, report: dict[str, Any], out: Path | None) -> int:
    """Print a report's table; with ``out``, write the report there as JSON too."""
    print(text)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {out}")
    return 0


def _selection(args: argparse.Namespace) -> int:
    """``citf cv --selection RUN``: the choice among the modes, rule by rule."""
    from citf_core.crossval import Protocol
    from citf_core.crossval.selection import markdown_selection, selection_report
    from citf_core.runtime import limit_blas_threads

    if args.recipe is not None:
        raise CliError("--selection reads a finished run: give no --recipe")
    if not args.protocol.is_file():
        raise CliError(f"--protocol {args.protocol}: no such file")
    if not args.selection.is_dir():
        raise CliError(f"--selection {args.selection}: no such run folder")
    limit_blas_threads(args.threads)
    try:
        protocol = Protocol.from_file(args.protocol, folds=args.folds)
        report = selection_report(protocol, args.selection, _fold_list(args.run_folds))
    except (ValueError, TypeError, KeyError, OSError) as exc:
        raise CliError(one_line(exc)) from exc
    return _emit(markdown_selection(report), report, args.out)


def _final(args: argparse.Namespace) -> int:
    """``citf cv --final``: the recipe trained on every fold; prints the checkpoint."""
    import torch

    from citf_core.crossval import Protocol, Recipe
    from citf_core.crossval.run import train_final

    if args.run_folds is not None:
        raise CliError("--final trains on every fold: give no --run-folds")
    torch.set_num_threads(args.threads)
    try:
        protocol = Protocol.from_file(args.protocol, folds=args.folds)
        checkpoint = train_final(protocol, Recipe.from_spec(args.recipe), args.out)
    except (ValueError, TypeError, KeyError) as exc:
        raise CliError(one_line(exc)) from exc
    print(f"final model of {args.recipe}: {checkpoint}")
    return 0
