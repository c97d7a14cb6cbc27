"""``citf features INPUT --out OUTPUT``: the 23 spec features of every track-table row."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from citf_cli.errors import CliError
from citf_cli.progress import Progress
from citf_cli.tables import numeric_column, read_table, table_format, where, write_table

if TYPE_CHECKING:
    import pandas as pd

INPUT_COLUMNS = ("t", "vehicle_id", "x", "y", "vx", "vy", "ax", "ay")
GRID_RTOL = 1e-3  # a time may sit this fraction of dt off the grid (float rounding in CSVs)
GAP_DECIMALS = 6  # gaps are rounded to 1 us before taking the most common one
DEFAULT_DT_S = 0.1  # a table of one time only has no gap to infer a step from


def register(sub: Any) -> None:
    """Add the ``features`` subcommand."""
    parser = sub.add_parser(
        "features",
        help="compute perceived-safety indices and behaviour criteria of a track table",
        description=(
            "Read a track table (CSV or Parquet with columns t, vehicle_id, x, y, vx, vy, "
            "ax, ay in SI units, world frame, uniform time step; an optional recording "
            "column, each recording computed on its own; other columns ignored) and write "
            "the 25 columns of shared/spec/FEATURES.md (frame, vehicle_id and the 23 "
            "features; recording first where the input has it), one row per input row, as "
            "CSV or Parquet by the output extension."
        ),
    )
    parser.add_argument("input", type=Path, help="track table, .csv or .parquet")
    parser.add_argument("--out", type=Path, required=True, help="output table, .csv or .parquet")
    parser.add_argument(
        "--dt-s", type=float, default=None, help="time step (s); default: a track's commonest gap"
    )
    parser.add_argument("--radius-m", type=float, default=50.0, help="interaction radius r (m)")
    parser.add_argument("--window-s", type=float, default=3.0, help="cumulative window (s)")
    parser.add_argument("--ttc-star-s", type=float, default=3.0, help="critical TTC of TET/TIT (s)")
    parser.add_argument("--ttc-max-s", type=float, default=10.0, help="TTC clip (s)")
    parser.set_defaults(handler=run)


def infer_dt(t_s: np.ndarray, vehicle: np.ndarray) -> float | None:
    """The most common positive gap (s) between successive times of one vehicle.

    t_s, vehicle: (R,). The mode, not the smallest gap, so that one stray time does not
    halve the step. Falls back to the gaps between distinct times when no vehicle has two;
    None for a single time.
    """
    codes = np.unique(vehicle, return_inverse=True)[1].reshape(-1)
    order = np.lexsort((t_s, codes))
    gaps = np.diff(t_s[order])[np.diff(codes[order]) == 0]
    if not (gaps > 0).any():
        gaps = np.diff(np.unique(t_s))
    gaps = np.round(gaps, GAP_DECIMALS)
    gaps = gaps[gaps > 0]
    if gaps.size == 0:
        return None
    values, counts = np.unique(gaps, return_counts=True)
    return float(values[counts.argmax()])  # a tie goes to the smaller gap


def grid_frames(t_s: np.ndarray, dt_s: float) -> tuple[np.ndarray, int | None]:
    """(R,) times -> (R,) frame indices from 0 on the grid of step ``dt_s`` most times lie
    on, and the index of the first time off that grid (None when there is none)."""
    k = (t_s - t_s.min()) / dt_s
    bins = round(1 / GRID_RTOL)  # the grid's phase: the most common fraction of a step
    phase = np.bincount(np.rint(np.mod(k, 1.0) * bins).astype(np.int64) % bins).argmax()
    k = k - phase / bins
    off = np.flatnonzero(np.abs(k - np.rint(k)) > GRID_RTOL)
    frame = np.rint(k).astype(np.int64)
    return frame - frame.min(), int(off[0]) if off.size else None


def recordings(df: pd.DataFrame, path: Path) -> list[tuple[str | None, np.ndarray]]:
    """(name, row positions) of each recording in order of appearance; one unnamed group
    when the table has no ``recording`` column (ids and times are per recording)."""
    if "recording" not in df.columns:
        return [(None, np.arange(len(df)))]
    missing = np.flatnonzero(df["recording"].isna().to_numpy())
    if missing.size:
        raise CliError(f"{path}: missing recording at {where(df, int(missing[0]))}")
    groups = df.groupby("recording", sort=False).indices
    return [(str(name), np.asarray(rows)) for name, rows in groups.items()]


def run(args: argparse.Namespace) -> int:
    """Handler of ``citf features``."""
    import pandas as pd

    from citf_core.features import OUTPUT_COLUMNS

    table_format(args.out)
    config = _config(args)
    df = read_table(args.input, INPUT_COLUMNS)
    cols = {c: numeric_column(df, c, args.input) for c in INPUT_COLUMNS if c != "vehicle_id"}
    ids = df["vehicle_id"].to_numpy()
    if pd.isna(df["vehicle_id"]).any():
        row = int(np.flatnonzero(pd.isna(df["vehicle_id"]).to_numpy())[0])
        raise CliError(f"{args.input}: missing vehicle_id at data row {row + 1}")
    frame = np.zeros(len(df), dtype=np.int64)
    plans = []
    for name, rows in recordings(df, args.input):
        label = f"{args.input}" + ("" if name is None else f": recording {name!r}")
        frame[rows], dt = _frames(df, rows, cols["t"], ids, args.dt_s, label)
        plans.append((label, rows, dt))
    features = np.zeros((len(df), len(OUTPUT_COLUMNS) - 2))
    total = sum(int(np.unique(frame[rows]).size) for _, rows, _ in plans)
    # delay: the bar appears only for inputs that take more than a couple of seconds.
    with Progress("features", "frame", total, delay_s=2.0) as bar:
        for label, rows, dt in plans:
            part = {c: v[rows] for c, v in cols.items()}
            features[rows] = _compute(frame[rows], ids[rows], part, dt, config, label, bar.update)
    out = pd.DataFrame(features, columns=list(OUTPUT_COLUMNS[2:]))
    out.insert(0, "vehicle_id", ids)
    out.insert(0, "frame", frame)
    if "recording" in df.columns:
        out.insert(0, "recording", df["recording"].to_numpy())
    write_table(out, args.out)
    return 0


def _config(args: argparse.Namespace) -> Any:
    from citf_core.features import FeatureConfig

    if args.dt_s is not None and not (math.isfinite(args.dt_s) and args.dt_s > 0):
        raise CliError(f"--dt-s must be a positive number of seconds, got {args.dt_s}")
    try:
        return FeatureConfig(
            graph_radius_m=args.radius_m,
            ttc_max_s=args.ttc_max_s,
            ttc_star_s=args.ttc_star_s,
            window_s=args.window_s,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from exc


def _frames(
    df: pd.DataFrame,
    rows: np.ndarray,
    t_s: np.ndarray,
    ids: np.ndarray,
    dt_s: float | None,
    label: str,
) -> tuple[np.ndarray, float]:
    """Frame indices and the step of one recording's rows; a time off the grid is an error."""
    t = t_s[rows]
    dt = dt_s if dt_s is not None else infer_dt(t, ids[rows])
    if dt is None:
        return np.zeros(rows.size, dtype=np.int64), DEFAULT_DT_S
    frame, off = grid_frames(t, dt)
    if off is not None:
        how = "given by --dt-s" if dt_s is not None else "the most common gap; --dt-s sets it"
        raise CliError(
            f"{label}: non-uniform time step: {where(df, int(rows[off]))} is not on the "
            f"{dt:g} s grid ({how})"
        )
    return frame, dt


def _compute(
    frame: np.ndarray,
    ids: np.ndarray,
    cols: dict[str, np.ndarray],
    dt: float,
    config: Any,
    label: str,
    progress: Callable[[int], object],
) -> np.ndarray:
    from citf_core.features import compute_table_features
    from citf_core.runtime import limit_blas_threads

    limit_blas_threads(1)
    pos = np.stack([cols["x"], cols["y"]], axis=1)
    vel = np.stack([cols["vx"], cols["vy"]], axis=1)
    acc = np.stack([cols["ax"], cols["ay"]], axis=1)
    try:
        return compute_table_features(frame, ids, pos, vel, acc, dt, config, progress)
    except ValueError as exc:
        raise CliError(f"{label}: {exc}") from exc
