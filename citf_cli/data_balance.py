"""``citf data val-groups``: validation groups with the training part's maneuver mix."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError


def add_val_groups(sub: Any) -> None:
    """Register ``citf data val-groups``."""
    p = sub.add_parser(
        "val-groups",
        help="choose validation recording groups whose maneuver mix matches training",
        description=(
            "Reads the maneuver labels of an existing sample folder (any split), counts "
            "them per recording group, and prints the set of groups (at most --max-groups, "
            "holding --min-share..--max-share of the windows) whose 9-class maneuver "
            "distribution is closest to the rest's. Labels only: no model is involved. "
            "Pass the result to `citf data samples --val-groups`."
        ),
    )
    p.add_argument("samples", type=Path, metavar="SAMPLES", help="folder of citf data samples")
    p.add_argument(
        "--group-regex",
        required=True,
        help="recording group: the first capture group (the whole match without one), "
        "as for citf data samples",
    )
    p.add_argument("--exclude", default="", help="comma-separated groups never chosen (test)")
    p.add_argument("--min-share", type=float, default=0.15, help="least share of windows")
    p.add_argument("--max-share", type=float, default=0.25, help="largest share of windows")
    p.add_argument("--max-groups", type=int, default=3, help="most groups in the set")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from citf_core.sampling.balance import balanced_groups, label_counts

    if not (args.samples / "manifest.json").is_file():
        raise CliError(f"not a sample folder (no manifest.json): {args.samples}")
    if args.max_groups < 1:
        raise CliError(f"--max-groups must be at least 1, got {args.max_groups}")
    exclude = [g for g in args.exclude.split(",") if g]
    try:
        counts = label_counts(args.samples, args.group_regex)
        choice = balanced_groups(counts, exclude, args.min_share, args.max_share, args.max_groups)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    held = sum(int(counts[g].sum()) for g in choice.groups)
    print(f"val groups: {','.join(choice.groups)}")
    print(
        f"windows: {held} ({choice.share:.1%}); maneuver-mix total variation to the rest: "
        f"{choice.total_variation:.3f}"
    )
    return 0
