"""``citf data plot-labels``: the maneuver labels of a recording's windows along its tracks."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_core.errors import one_line


def add_plot_labels(sub: Any) -> None:
    """Register ``citf data plot-labels``."""
    p = sub.add_parser(
        "plot-labels",
        help="draw a recording's tracks with each window's lateral label (PNG)",
        description=(
            "Reads a samples folder (every split) and draws, for the vehicles of one recording "
            "with the most turns and lane changes, the target's position at each window's "
            "current time coloured by its lateral label (keep / left / right): a check of "
            "the labelling rule on real tracks."
        ),
    )
    p.add_argument("samples", type=Path, metavar="SAMPLES", help="folder of citf data samples")
    p.add_argument("--recording", required=True, help="recording name (as in the samples)")
    p.add_argument("--tracks", type=int, default=8, help="how many vehicles to draw")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from citf_core.reporting.labels import labelled_tracks_figure
    from citf_core.sampling.shards import load_all_splits

    if args.tracks < 1:
        raise CliError(f"--tracks must be at least 1, got {args.tracks}")
    if args.out.suffix.lower() != ".png" or not args.out.parent.is_dir():
        raise CliError(f"--out {args.out}: a .png file in an existing folder")
    try:
        samples = load_all_splits(args.samples)
        labelled_tracks_figure(samples, args.recording, args.out, args.tracks)
    except ValueError as exc:
        raise CliError(one_line(exc)) from exc
    print(f"wrote {args.out}")
    return 0
