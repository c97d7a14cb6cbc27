"""``citf data compare``: calibration measures of several track tables side by side;
``citf data spacetime``: the speed field of a simulated highway (stop-and-go waves).

``citf data compare real=data/us101.parquet 'sim=data/sim/highway-*/tracks.parquet'
--json out.json --plots docs/figures/calibration-highway.png`` reads each named group of
tables one table at a time (``citf_core/data/calibration/``), prints a Markdown table and
writes the summaries as JSON and the distributions as one PNG of histograms.
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path
from typing import Any

from citf_cli.errors import FILE_ERRORS, CliError
from citf_core.errors import one_line

READ_ERRORS: tuple[type[BaseException], ...] = (*FILE_ERRORS, ValueError, KeyError)

# (label, summary key path, format) of the printed table's rows
ROWS = (
    ("vehicle-hours", ("vehicle_h",), "{:.1f}"),
    ("tracks", ("tracks",), "{:d}"),
    ("speed p5 / p50 / p95 (m/s)", ("distributions", "speed_mps"), "pct"),
    ("share of time below 2 m/s", ("stopped_share",), "{:.3f}"),
    ("acceleration p5 / p50 / p95 (m/s²)", ("distributions", "accel_mps2"), "pct"),
    ("share of time braking harder than 2 m/s²", ("accel_below_minus_2_share",), "{:.3f}"),
    ("time headway p5 / p50 / p95 (s)", ("distributions", "headway_s"), "pct"),
    ("share of headways below 1 s", ("headway_below_1s_share",), "{:.3f}"),
    ("lane changes per vehicle-km", ("lane_changes_per_vehicle_km",), "{:.2f}"),
    ("lane changes per vehicle-hour", ("lane_changes_per_vehicle_h",), "{:.1f}"),
    ("lane-change duration p5 / p50 / p95 (s)", ("distributions", "lc_duration_s"), "pct"),
    ("lane changes measured / censored", ("lc_counts",), "{}"),
    ("speed swings per vehicle-minute", ("swings_per_vehicle_min",), "{:.2f}"),
    ("swing amplitude p5 / p50 / p95 (m/s)", ("distributions", "swing_amplitude_mps"), "pct"),
    ("swing period p5 / p50 / p95 (s)", ("distributions", "swing_period_s"), "pct"),
)
PLOTS = (
    ("speed_mps", "speed (m/s)", (0, 35)),
    ("accel_mps2", "acceleration (m/s²)", (-5, 5)),
    ("headway_s", "time headway (s)", (0, 8)),
    ("lc_duration_s", "lane-change duration (s)", (0, 10)),
    ("swing_amplitude_mps", "swing amplitude (m/s)", (0, 12)),
    ("swing_period_s", "swing period (s)", (0, 12)),
)


def add_compare(sub: Any) -> None:
    """Register ``citf data compare``."""
    p = sub.add_parser("compare", help="speed, headway, lane-change, oscillation distributions")
    p.add_argument(
        "groups",
        nargs="+",
        metavar="NAME=GLOB",
        help="a name and the table(s) of that group (a quoted glob)",
    )
    p.add_argument("--json", type=Path, default=None, help="write the summaries here")
    p.add_argument("--plots", type=Path, default=None, help="write histograms here (.png)")
    p.add_argument("--every-s", type=float, default=0.5, help="row spacing of distributions, s")
    p.add_argument(
        "--piece-s",
        type=float,
        default=10.0,
        help="cut tracks into pieces of at most this many s (0: whole tracks)",
    )
    p.set_defaults(handler=_run_compare)


def add_spacetime(sub: Any) -> None:
    """Register ``citf data spacetime``."""
    p = sub.add_parser("spacetime", help="speed over position and time of a straight road (PNG)")
    p.add_argument("table", type=Path, help="canonical table of a road along +x (SUMO highway)")
    p.add_argument("--out", type=Path, required=True, help="output .png")
    p.add_argument("--lane", type=int, default=None, help="only this lane id (default: all)")
    p.set_defaults(handler=_run_spacetime)


def _run_spacetime(args: argparse.Namespace) -> int:
    import numpy as np

    from citf_core.data.table import read_track_table

    if args.out.suffix.lower() != ".png":
        raise CliError(f"--out must end in .png, got {args.out.name!r}")
    try:
        df = read_track_table(args.table)
    except READ_ERRORS as exc:
        raise CliError(f"{args.table}: {one_line(exc)}") from exc
    keep = np.cos(df["heading"].to_numpy()) > 0.95  # along +x: the main road, not ramps
    if args.lane is not None:
        keep &= (df["lane_id"] == args.lane).fillna(False).to_numpy()
    df = df.loc[keep]
    if df.empty:
        raise CliError(f"{args.table}: no rows along +x" + (f" in lane {args.lane}" if
                       args.lane is not None else ""))  # fmt: skip
    speed = np.hypot(df["vx"].to_numpy(), df["vy"].to_numpy())
    x_edges = np.arange(df["x"].min(), df["x"].max() + 20.0, 20.0)
    t_edges = np.arange(df["t"].min(), df["t"].max() + 5.0, 5.0)
    total, _, _ = np.histogram2d(df["t"], df["x"], [t_edges, x_edges], weights=speed)
    count, _, _ = np.histogram2d(df["t"], df["x"], [t_edges, x_edges])
    mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    _plot_spacetime(mean, t_edges, x_edges, args.out, args.table.parent.name)
    return 0


def _plot_spacetime(mean: Any, t_edges: Any, x_edges: Any, path: Path, title: str) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4))
    image = ax.pcolormesh(t_edges / 60.0, x_edges, mean.T, cmap="RdYlGn", vmin=0, vmax=30)
    fig.colorbar(image, ax=ax, label="mean speed (m/s), 5 s x 20 m cells")
    ax.set_xlabel("time (min)")
    ax.set_ylabel("position along the road (m)")
    ax.set_title(title)
    fig.tight_layout()
    _save(fig, plt, path)


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise CliError("plots need matplotlib (pip install 'citf[dev]')") from exc
    return plt


def _save(fig: Any, plt: Any, path: Path) -> None:
    try:
        fig.savefig(path, dpi=80)
    except OSError as exc:
        raise CliError(f"{path}: {one_line(exc)}") from exc
    finally:
        plt.close(fig)


def _groups(specs: list[str]) -> dict[str, list[Path]]:
    groups: dict[str, list[Path]] = {}
    for spec in specs:
        name, sep, pattern = spec.partition("=")
        if not sep or not name or not pattern:
            raise CliError(f"expected NAME=GLOB, got {spec!r}")
        if name in groups:
            raise CliError(f"group {name!r} given twice")
        paths = sorted(Path(p) for p in glob.glob(pattern))
        if not paths:
            raise CliError(f"{name}: no table matches {pattern!r}")
        groups[name] = paths
    return groups


def _run_compare(args: argparse.Namespace) -> int:
    from citf_core.data.calibration.measures import measure_table, merge, summarise
    from citf_core.data.table import read_track_table

    if not 0 < args.every_s <= 60 or not 0 <= args.piece_s <= 3600:
        raise CliError("--every-s must be in (0, 60] and --piece-s in [0, 3600]")
    if args.plots is not None and args.plots.suffix.lower() != ".png":
        raise CliError(f"--plots must end in .png, got {args.plots.name!r}")
    piece = args.piece_s or None
    measured = {}
    for name, paths in _groups(args.groups).items():
        parts = []
        for path in paths:
            try:
                parts.append(measure_table(read_track_table(path), args.every_s, piece))
            except READ_ERRORS as exc:
                raise CliError(f"{path}: {one_line(exc)}") from exc
            print(f"measured {path}", file=sys.stderr)
        measured[name] = merge(parts)
    summaries = {
        name: summarise(m) | {"tables": [str(p) for p in paths]}
        for (name, m), paths in zip(measured.items(), _groups(args.groups).values(), strict=True)
    }
    print(markdown_table(summaries))
    if args.json is not None:
        args.json.write_text(json.dumps(summaries, indent=2, sort_keys=True) + "\n")
    if args.plots is not None:
        plot_histograms({n: m.samples for n, m in measured.items()}, args.plots)
    return 0


def _cell(summary: dict[str, Any], key: tuple[str, ...], fmt: str) -> str:
    if key == ("lc_counts",):
        return f"{summary['lane_changes'] - summary['censored']} / {summary['censored']}"
    value: Any = summary
    for k in key:
        value = value[k]
    if fmt == "pct":
        if not value.get("n"):
            return "–"
        return f"{value['p5']:.1f} / {value['p50']:.1f} / {value['p95']:.1f}"
    return fmt.format(value)


def markdown_table(summaries: dict[str, dict[str, Any]]) -> str:
    """The summaries as a Markdown table, one column per group."""
    names = list(summaries)
    lines = ["| measure | " + " | ".join(names) + " |", "|---" + "|---:" * len(names) + "|"]
    for label, key, fmt in ROWS:
        cells = [_cell(summaries[n], key, fmt) for n in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_histograms(samples: dict[str, dict[str, Any]], path: Path) -> None:
    """One panel per distribution, each group's density as a step line."""
    import numpy as np

    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for ax, (key, label, (lo, hi)) in zip(axes.ravel(), PLOTS, strict=True):
        bins = np.linspace(lo, hi, 41)
        for name, s in samples.items():
            values = np.clip(s[key], lo, hi)
            if len(values):
                ax.hist(
                    values,
                    bins=bins,
                    density=True,
                    histtype="step",
                    lw=1.5,
                    label=f"{name} (n={len(values)})",
                )
        ax.set_xlabel(label)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, plt, path)
