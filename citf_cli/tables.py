"""Reading and writing CSV/Parquet tables for the CLI, with one-line errors.

pandas is imported lazily: it belongs to the ``data`` extra, and ``citf --help`` should
not pay for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from citf_cli.errors import CliError
from citf_core.errors import one_line
from citf_core.io import atomic_path

if TYPE_CHECKING:
    import pandas as pd


def _pandas() -> object:
    try:
        import pandas
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise CliError("this command needs the 'data' extra: pip install 'citf[data]'") from exc
    return pandas


def table_format(path: Path) -> str:
    """'csv' or 'parquet' from the file extension."""
    suffix = path.suffix.lower()
    if suffix in {".csv", ".txt"}:
        return "csv"
    if suffix in {".parquet", ".pq"}:
        return "parquet"
    raise CliError(f"{path}: unknown table format {suffix!r} (use .csv or .parquet)")


def read_table(path: Path, columns: Sequence[str]) -> pd.DataFrame:
    """The table at ``path`` (CSV or Parquet), checked to have ``columns``."""
    pd = _pandas()
    fmt = table_format(path)
    if not path.is_file():
        raise CliError(f"{path}: no such file")
    try:
        df = pd.read_csv(path) if fmt == "csv" else pd.read_parquet(path)  # type: ignore[attr-defined]
    except Exception as exc:  # any parser failure is a bad file, reported in one line
        raise CliError(f"{path}: cannot read {fmt}: {one_line(exc, first_only=True)}") from exc
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise CliError(f"{path}: missing column(s) {', '.join(missing)}")
    return df


def numeric_column(df: pd.DataFrame, name: str, path: Path) -> np.ndarray:
    """Column ``name`` as finite float64, or a CliError naming the first bad row."""
    pd = _pandas()
    values = pd.to_numeric(df[name], errors="coerce").to_numpy(dtype=np.float64)  # type: ignore[attr-defined]
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        row = int(bad[0])
        raw = df[name].iloc[row]
        kind = (
            "non-numeric" if isinstance(raw, str) and np.isnan(values[row]) else "NaN or infinite"
        )
        shown = repr(raw) if isinstance(raw, str) else str(raw)
        raise CliError(f"{path}: {kind} value {shown} in column {name!r} at {where(df, row)}")
    return values


def where(df: pd.DataFrame, row: int) -> str:
    """'data row N (t=..., vehicle_id=...)' for a 0-based row, naming what the table has."""
    context = [f"{c}={df[c].iloc[row]}" for c in ("t", "vehicle_id") if c in df.columns]
    return f"data row {row + 1}" + (f" ({', '.join(context)})" if context else "")


def write_table(df: pd.DataFrame, path: Path) -> None:
    """Write ``df`` as CSV or Parquet (by extension), atomically."""
    fmt = table_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        if fmt == "csv":
            df.to_csv(tmp, index=False)
        else:
            df.to_parquet(tmp, index=False)
