"""``citf data``: convert native data sets to the canonical table, and generate SUMO data.

Each sub-subcommand is one ``_add_<name>`` function that registers its parser and
handler, so adding one (``samples``) is adding one function to ``SUBCOMMANDS``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from citf_cli.data_balance import add_val_groups
from citf_cli.data_compare import add_compare, add_spacetime
from citf_cli.data_labels import add_plot_labels
from citf_cli.data_samples import add_samples
from citf_cli.data_sumo import add_sumo, add_sumo_set
from citf_cli.errors import CliError
from citf_cli.progress import Progress, is_terminal
from citf_core.data.formats import NATIVE_FORMATS
from citf_core.errors import one_line
from citf_core.io import atomic_path

TABLE_SUFFIXES = (".parquet", ".csv")


MAX_HZ = 1000.0  # resampling rate: the output grows with it, so a typo cannot fill memory


def register(subparsers: Any) -> None:
    """Add ``data`` and its sub-subcommands to the top-level parser."""
    parser = subparsers.add_parser(
        "data", help="convert and generate trajectory data", description=__doc__
    )
    sub = parser.add_subparsers(dest="data_command", metavar="SUBCOMMAND")
    sub.required = True
    for add in SUBCOMMANDS:
        add(sub)


def _add_convert(sub: Any) -> None:
    p = sub.add_parser("convert", help="convert a native data set to the canonical table")
    # Checked in the handler, not by argparse `choices`, so a bad value is a one-line error.
    p.add_argument("--format", required=True, help=f"input format: {', '.join(NATIVE_FORMATS)}")
    p.add_argument("input", type=Path, metavar="INPUT", help="file (or CommonRoad folder)")
    p.add_argument("--out", type=Path, required=True, help="output table, .parquet or .csv")
    p.add_argument("--hz", type=float, default=None, help="resample to this rate (e.g. 10)")
    p.add_argument("--sumo-vtypes", type=Path, default=None, help="SUMO XML with the vTypes")
    p.add_argument("--sumo-net", type=Path, default=None, help="SUMO net for lane ids")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(handler=_run_convert)


def _make_source(args: argparse.Namespace) -> Any:
    from citf_core.data.sources import make_source

    # The sources' own bars are tqdm's: shown on a terminal only.
    progress = not args.no_progress and is_terminal()
    return make_source(args.format, progress, args.sumo_vtypes, args.sumo_net)


def _run_convert(args: argparse.Namespace) -> int:
    if args.format not in NATIVE_FORMATS:
        raise CliError(f"unknown format {args.format!r} (choose from {', '.join(NATIVE_FORMATS)})")
    if not args.input.exists():
        raise CliError(f"input not found: {args.input}")
    _check_table_path(args.out)
    if args.hz is not None and not 0 < args.hz <= MAX_HZ:
        raise CliError(f"--hz must be positive and at most {MAX_HZ:g}, got {args.hz}")
    from citf_core.data.resample import resample_track_table
    from citf_core.data.sources.base import MIN_TRACK_ROWS
    from citf_core.data.writer import TrackTableWriter

    def write(writer: TrackTableWriter) -> None:
        source = _user_errors(lambda: _make_source(args))
        bar = Progress("rows written", "rows", enabled=not args.no_progress)
        for chunk in source.iter_tables(args.input):
            writer.write(resample_track_table(chunk, args.hz) if args.hz else chunk)
            bar.update(len(chunk))
        bar.close()
        if writer.rows == 0:
            raise CliError(f"{args.input}: no track with {MIN_TRACK_ROWS} or more samples")
        print(
            f"wrote {writer.rows} rows to {args.out} ({source.report.summary()})", file=sys.stderr
        )

    _write_table(args.out, write, args.input)
    return 0


def _check_table_path(path: Path) -> None:
    if path.suffix.lower() not in TABLE_SUFFIXES:
        raise CliError(f"--out must end in .parquet or .csv, got {path.name!r}")
    if not path.parent.exists():
        raise CliError(f"output folder does not exist: {path.parent}")


def _user_errors(make: Callable[[], Any]) -> Any:
    try:
        return make()
    except (ValueError, OSError) as exc:
        raise CliError(one_line(exc)) from exc


def _write_table(out: Path, write: Callable[[Any], None], source: Path) -> None:
    """Run ``write`` on a table writer whose file replaces ``out`` only on success; errors
    reading ``source`` are one-line CliErrors."""
    from citf_core.data.writer import TrackTableWriter

    with atomic_path(out) as partial, TrackTableWriter(partial) as writer:
        try:
            write(writer)
        except (ValueError, OSError, KeyError) as exc:
            raise CliError(one_line(exc)) from exc
        except (TypeError, IndexError, AttributeError) as exc:
            # a cell of the wrong kind (text in a number column, an empty table where
            # a row is needed) reaching the reader's arithmetic
            kind = type(exc).__name__
            raise CliError(f"{source}: malformed input ({kind}: {one_line(exc)})") from exc


SUBCOMMANDS: tuple[Callable[[Any], None], ...] = (
    _add_convert,
    add_sumo,
    add_sumo_set,
    add_compare,
    add_spacetime,
    add_samples,
    add_val_groups,
    add_plot_labels,
)
