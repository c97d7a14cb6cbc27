"""The canonical track table every data source converts to.

One row is one vehicle at one instant, in SI units and a right-handed world frame:

==============  ==========  ===========================================================
column          dtype       meaning
==============  ==========  ===========================================================
recording       str         recording / scene name; ids and time steps are per recording
t               float64     time in s since the recording's time origin
vehicle_id      int64       track id, unique within a recording (one id = one track)
x, y            float64     position of the vehicle *centre* in m, world frame
vx, vy          float64     velocity in m/s, world frame
ax, ay          float64     acceleration in m/s², world frame
heading         float64     yaw in rad, counter-clockwise from +x, in (-pi, pi]
length, width   float64     bounding box in m (length along the heading)
lane_id         Int64       lane index, 1 = leftmost in the direction of travel; <NA>
                            where the source cannot tell
vehicle_class   str         lower-case class or type name (``car``, ``truck``, SUMO vType)
==============  ==========  ===========================================================

Rules that :func:`validate_track_table` enforces: no missing or extra column, numbers are
finite, ``(recording, t, vehicle_id)`` is unique, and every track is sampled on one time
step per recording with no gaps (a source that has gaps splits the track). Rows of one
track appear in increasing time; writers sort by ``(recording, vehicle_id, t)``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

FLOAT_COLUMNS = ("t", "x", "y", "vx", "vy", "ax", "ay", "heading", "length", "width")
COLUMNS = (
    "recording",
    "t",
    "vehicle_id",
    "x",
    "y",
    "vx",
    "vy",
    "ax",
    "ay",
    "heading",
    "length",
    "width",
    "lane_id",
    "vehicle_class",
)
SORT_KEYS = ["recording", "vehicle_id", "t"]
# Time stamps are sums of float steps (0.1 s is not exact in binary): compare steps with a
# tolerance far below any real sampling step but far above rounding noise.
DT_RTOL = 1e-3


def empty_track_table() -> pd.DataFrame:
    """A table with the canonical columns and dtypes and no rows."""
    return coerce_track_table(pd.DataFrame({c: [] for c in COLUMNS}))


def coerce_track_table(df: pd.DataFrame) -> pd.DataFrame:
    """The canonical columns of ``df`` in canonical order and dtypes (no checks of values).

    Raises ``ValueError`` when a column is missing or cannot be converted.
    """
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"track table: missing column(s) {', '.join(missing)}")
    out = pd.DataFrame(index=range(len(df)))
    for col in COLUMNS:
        values = df[col].to_numpy()
        try:
            if col in FLOAT_COLUMNS:
                out[col] = np.asarray(values, dtype=np.float64)
            elif col == "vehicle_id":
                out[col] = np.asarray(values, dtype=np.int64)
            elif col == "lane_id":
                out[col] = pd.Series(values, index=out.index).astype("Int64")
            else:
                out[col] = pd.Series(values).astype(str).to_numpy()
        except (TypeError, ValueError) as exc:
            raise ValueError(f"track table: column {col!r} is not convertible: {exc}") from exc
    return out


def validate_track_table(df: pd.DataFrame) -> None:
    """Raise ``ValueError`` with a one-line message if ``df`` breaks the canonical schema.

    Checks, in order: column set, dtypes, finite numbers, positive box sizes, unique
    ``(recording, t, vehicle_id)``, time increasing along each track, and one uniform time
    step per recording without gaps.
    """
    _check_columns(df)
    _check_values(df)
    if len(df) == 0:
        return
    dup = df.duplicated(subset=["recording", "t", "vehicle_id"])
    if dup.any():
        row = df[dup].iloc[0]
        raise ValueError(
            f"duplicate (recording, t, vehicle_id) = ({row.recording}, {row.t}, {row.vehicle_id})"
        )
    recording_time_steps(df)


def _check_columns(df: pd.DataFrame) -> None:
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"missing column(s): {', '.join(missing)}")
    extra = [str(c) for c in df.columns if c not in COLUMNS]
    if extra:
        raise ValueError(f"unexpected column(s): {', '.join(extra)}")
    for col in (*FLOAT_COLUMNS, "vehicle_id", "lane_id"):
        if not pd.api.types.is_numeric_dtype(df[col]):
            raise ValueError(f"column {col!r} is not numeric (dtype {df[col].dtype})")
    if not pd.api.types.is_integer_dtype(df["vehicle_id"]):
        raise ValueError(f"column 'vehicle_id' is not integer (dtype {df['vehicle_id'].dtype})")


def _check_values(df: pd.DataFrame) -> None:
    for col in FLOAT_COLUMNS:
        values = df[col].to_numpy(dtype=np.float64, na_value=np.nan)
        bad = ~np.isfinite(values)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"column {col!r} has NaN/inf at row {i} ({_where(df, i)})")
    for col in ("length", "width"):
        bad_size = df[col].to_numpy() <= 0
        if bad_size.any():
            i = int(np.flatnonzero(bad_size)[0])
            raise ValueError(f"column {col!r} is not positive at row {i} ({_where(df, i)})")
    for col in ("recording", "vehicle_class"):
        if df[col].isna().any():
            i = int(np.flatnonzero(df[col].isna().to_numpy())[0])
            raise ValueError(f"column {col!r} is missing at row {i}")


def _where(df: pd.DataFrame, i: int) -> str:
    row = df.iloc[i]
    return f"recording {row.recording}, vehicle {row.vehicle_id}, t={row.t}"


def recording_time_steps(df: pd.DataFrame) -> dict[str, float]:
    """The time step in s of each recording, checking every track is sampled on it.

    A track whose time goes backwards, or steps by anything but the recording's step (a
    gap or a jitter), raises ``ValueError``. Recordings whose tracks all have one row get
    step ``nan``.
    """
    rec = df["recording"].to_numpy()
    vid = df["vehicle_id"].to_numpy()
    t = df["t"].to_numpy(dtype=np.float64)
    same_track = (rec[1:] == rec[:-1]) & (vid[1:] == vid[:-1])
    dt = np.diff(t)
    back = same_track & (dt <= 0)
    if back.any():
        i = int(np.flatnonzero(back)[0]) + 1
        raise ValueError(f"time goes backwards or repeats at row {i} ({_where(df, i)})")
    steps: dict[str, float] = {}
    step_rec = rec[1:][same_track]
    step_dt = dt[same_track]
    rows = np.flatnonzero(same_track) + 1
    for name in pd.unique(rec):
        mask = step_rec == name
        if not mask.any():
            steps[str(name)] = float("nan")
            continue
        dt_rec = float(np.median(step_dt[mask]))
        off = np.abs(step_dt[mask] - dt_rec) > DT_RTOL * dt_rec
        if off.any():
            i = int(rows[mask][np.flatnonzero(off)[0]])
            raise ValueError(
                f"non-uniform time step in recording {name}: {step_dt[mask][off][0]:.6g} s "
                f"instead of {dt_rec:.6g} s at row {i} ({_where(df, i)})"
            )
        steps[str(name)] = dt_rec
    return steps


def sort_track_table(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` sorted by ``(recording, vehicle_id, t)`` with a fresh index."""
    return df.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)


def read_track_table(path: Path) -> pd.DataFrame:
    """Read a canonical table from ``.parquet`` or ``.csv`` and validate it."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        raw = pd.read_parquet(path)
    elif suffix == ".csv":
        raw = pd.read_csv(path, dtype={"recording": str, "vehicle_class": str})
    else:
        raise ValueError(f"{path}: unknown table format {suffix!r} (use .parquet or .csv)")
    df = coerce_track_table(raw)
    validate_track_table(df)
    return df


def iter_recordings(path: Path) -> Iterator[tuple[str, pd.DataFrame]]:
    """(name, validated table) per recording of a canonical file, one in memory at a time.

    Parquet is read recording by recording (a filtered scan, so memory is bounded by the
    largest recording); a CSV has no index to filter by and is read whole first.
    """
    path = Path(path)
    if path.suffix.lower() != ".parquet":
        df = read_track_table(path)
        for name, part in df.groupby("recording", sort=True):
            yield str(name), part
        return
    import pyarrow.parquet as pq

    try:
        names = pq.read_table(path, columns=["recording"]).column("recording").unique()
    except Exception as exc:  # pyarrow raises several types for a missing column or a bad file
        raise ValueError(f"{path}: cannot read parquet: {exc}") from exc
    for name in sorted(str(n) for n in names.to_pylist()):
        raw = pd.read_parquet(path, filters=[("recording", "==", name)])
        df = coerce_track_table(raw)
        validate_track_table(df)
        yield name, df


def write_track_table(df: pd.DataFrame, path: Path) -> None:
    """Validate ``df`` and write it, sorted, as ``.parquet`` or ``.csv`` (by extension)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise ValueError(f"{path}: unknown table format {suffix!r} (use .parquet or .csv)")
    out = sort_track_table(coerce_track_table(df))
    validate_track_table(out)
    if suffix == ".parquet":
        out.to_parquet(path, index=False)
    else:
        out.to_csv(path, index=False)
