"""``citf features INPUT --out OUTPUT``: the 23 spec features of every track-table row."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from citf_cli.errors import CliError
from citf_cli.progress import Progress
from citf_cli.tables import numeric_column, read_table, table_format, write_table

INPUT_COLUMNS = ("t", "vehicle_id", "x", "y", "vx", "vy", "ax", "ay")
GRID_RTOL = 1e-3  # a time may sit this fraction of dt off the grid (float rounding in CSVs)


def register(sub: Any) -> None:
    """Add the ``features`` subcommand."""
    parser = sub.add_parser(
        "features",
        help="compute perceived-safety indices and behaviour criteria of a track table",
        description=(
            "Read a track table (CSV or Parquet with columns t, vehicle_id, x, y, vx, vy, "
            "ax, ay in SI units, world frame, uniform time step; extra columns ignored) and "
            "write the 25 columns of shared/spec/FEATURES.md (frame, vehicle_id and the 23 "
            "features), one row per input row, as CSV or Parquet by the output extension."
        ),
    )
    parser.add_argument("input", type=Path, help="track table, .csv or .parquet")
    parser.add_argument("--out", type=Path, required=True, help="output table, .csv or .parquet")
    parser.add_argument("--radius-m", type=float, default=50.0, help="interaction radius r (m)")
    parser.add_argument("--window-s", type=float, default=3.0, help="cumulative window (s)")
    parser.add_argument("--ttc-star-s", type=float, default=3.0, help="critical TTC of TET/TIT (s)")
    parser.add_argument("--ttc-max-s", type=float, default=10.0, help="TTC clip (s)")
    parser.set_defaults(handler=run)


def frames_from_times(t_s: np.ndarray) -> tuple[np.ndarray, float]:
    """(R,) times -> (R,) integer frame indices and the grid step dt (s).

    dt is the smallest gap between distinct times; every time must lie on t0 + k*dt.
    """
    times = np.unique(t_s)
    if times.size < 2:
        return np.zeros(t_s.shape, dtype=np.int64), 0.1
    dt = float(np.diff(times).min())
    k = (times - times[0]) / dt
    off = np.abs(k - np.rint(k))
    if off.max() > GRID_RTOL:
        bad = float(times[int(off.argmax())])
        raise CliError(f"non-uniform time step: t = {bad!r} s is not on the {dt:g} s grid")
    return np.rint((t_s - times[0]) / dt).astype(np.int64), dt


def run(args: argparse.Namespace) -> int:
    """Handler of ``citf features``."""
    import pandas as pd

    from citf_core.features import OUTPUT_COLUMNS, FeatureConfig

    table_format(args.out)
    try:
        config = FeatureConfig(
            graph_radius_m=args.radius_m,
            ttc_max_s=args.ttc_max_s,
            ttc_star_s=args.ttc_star_s,
            window_s=args.window_s,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    df = read_table(args.input, INPUT_COLUMNS)
    cols = {c: numeric_column(df, c, args.input) for c in INPUT_COLUMNS if c != "vehicle_id"}
    ids = df["vehicle_id"].to_numpy()
    if pd.isna(df["vehicle_id"]).any():
        row = int(np.flatnonzero(pd.isna(df["vehicle_id"]).to_numpy())[0])
        raise CliError(f"{args.input}: missing vehicle_id at data row {row + 1}")
    frame, dt = frames_from_times(cols["t"])
    features = _compute(frame, ids, cols, dt, config, args.input)
    out = pd.DataFrame(features, columns=list(OUTPUT_COLUMNS[2:]))
    out.insert(0, "vehicle_id", ids)
    out.insert(0, "frame", frame)
    write_table(out, args.out)
    return 0


def _compute(
    frame: np.ndarray,
    ids: np.ndarray,
    cols: dict[str, np.ndarray],
    dt: float,
    config: Any,
    path: Path,
) -> np.ndarray:
    from citf_core.features import compute_table_features
    from citf_core.runtime import limit_blas_threads

    limit_blas_threads(1)
    pos = np.stack([cols["x"], cols["y"]], axis=1)
    vel = np.stack([cols["vx"], cols["vy"]], axis=1)
    acc = np.stack([cols["ax"], cols["ay"]], axis=1)
    # delay: the bar appears only for inputs that take more than a couple of seconds.
    with Progress("features", "frame", int(np.unique(frame).size), delay_s=2.0) as bar:
        try:
            return compute_table_features(frame, ids, pos, vel, acc, dt, config, bar.update)
        except ValueError as exc:
            raise CliError(f"{path}: {exc}") from exc
