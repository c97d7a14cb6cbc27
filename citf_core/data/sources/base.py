"""The common base of every data-source adapter and the report each conversion fills in."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass, fields
from pathlib import Path
from typing import ClassVar

import pandas as pd

from citf_core.data.table import (
    coerce_track_table,
    empty_track_table,
    sort_track_table,
    validate_track_table,
)

# A track needs three samples for a second derivative; shorter fragments (a vehicle seen
# at the edge of the field of view) carry no usable motion and are dropped, and counted.
MIN_TRACK_ROWS = 3


@dataclass
class ConversionReport:
    """Counts of what a conversion did to the input; filled in while streaming."""

    rows_in: int = 0
    rows_out: int = 0
    tracks: int = 0
    exact_duplicates_dropped: int = 0
    conflicting_rows_dropped: int = 0
    id_reuse_splits: int = 0
    short_tracks_dropped: int = 0

    def summary(self) -> str:
        """One line ``name=value`` for every count."""
        return ", ".join(f"{f.name}={getattr(self, f.name)}" for f in fields(self))


class TrackSource(ABC):
    """One adapter per native format: it turns an input path into canonical tables.

    Subclasses implement :meth:`iter_tables`, yielding canonical tables that each hold
    whole tracks (so a 1.5 GB input never has to be in memory at once).
    """

    format_name: ClassVar[str]

    def __init__(self, progress: bool = False) -> None:
        self.progress = progress
        self.report = ConversionReport()

    @abstractmethod
    def iter_tables(self, path: Path) -> Iterator[pd.DataFrame]:
        """Canonical tables of whole tracks read from ``path``; raises ``ValueError``."""

    def load(self, path: Path) -> pd.DataFrame:
        """The whole input as one validated canonical table, sorted by track and time."""
        parts = list(self.iter_tables(Path(path)))
        df = pd.concat(parts, ignore_index=True) if parts else empty_track_table()
        df = sort_track_table(coerce_track_table(df))
        validate_track_table(df)
        return df

    def finish(self, df: pd.DataFrame) -> pd.DataFrame:
        """Drop tracks shorter than ``MIN_TRACK_ROWS``, count the rest, coerce the dtypes."""
        sizes = df.groupby(["recording", "vehicle_id"], sort=False)["t"].transform("size")
        short = sizes < MIN_TRACK_ROWS
        if short.any():
            self.report.short_tracks_dropped += int(
                df.loc[short, ["recording", "vehicle_id"]].drop_duplicates().shape[0]
            )
            df = df.loc[~short]
        out = coerce_track_table(df.reset_index(drop=True))
        self.report.rows_out += len(out)
        self.report.tracks += int(out[["recording", "vehicle_id"]].drop_duplicates().shape[0])
        return out


def require_columns(df: pd.DataFrame, columns: tuple[str, ...], where: str) -> None:
    """Raise ``ValueError`` naming the columns of ``columns`` that ``df`` lacks."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{where}: missing column(s) {', '.join(missing)}")
