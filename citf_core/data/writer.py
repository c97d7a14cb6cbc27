"""Streaming writer of the canonical table, so converting a 1.5 GB file needs bounded memory."""

from __future__ import annotations

import math
from pathlib import Path
from types import TracebackType

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from citf_core.data.table import (
    DT_RTOL,
    coerce_track_table,
    recording_time_steps,
    sort_track_table,
    validate_track_table,
)


class TrackTableWriter:
    """Append chunks of whole tracks to one ``.parquet`` or ``.csv`` file.

    Each chunk is validated on its own; across chunks the writer checks what a single
    chunk cannot: a track appears in one chunk only, and a recording keeps one time step.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.suffix = self.path.suffix.lower()
        if self.suffix not in (".parquet", ".csv"):
            raise ValueError(f"{path}: unknown table format {self.suffix!r} (use .parquet or .csv)")
        self.rows = 0
        self._tracks: set[tuple[str, int]] = set()
        self._steps: dict[str, float] = {}
        self._parquet: pq.ParquetWriter | None = None
        self._csv_started = False

    def write(self, chunk: pd.DataFrame) -> None:
        """Validate and append ``chunk`` (rows of whole tracks, any order)."""
        df = sort_track_table(coerce_track_table(chunk))
        validate_track_table(df)
        self._check_across_chunks(df)
        if self.suffix == ".parquet":
            table = pa.Table.from_pandas(df, preserve_index=False)
            if self._parquet is None:
                self._parquet = pq.ParquetWriter(self.path, table.schema)
            self._parquet.write_table(table)
        else:
            df.to_csv(
                self.path,
                mode="a" if self._csv_started else "w",
                header=not self._csv_started,
                index=False,
            )
            self._csv_started = True
        self.rows += len(df)

    def _check_across_chunks(self, df: pd.DataFrame) -> None:
        keys = set(zip(df["recording"].astype(str), df["vehicle_id"].astype(int), strict=True))
        again = keys & self._tracks
        if again:
            rec, vid = sorted(again)[0]
            raise ValueError(f"track {vid} of recording {rec} appears in two chunks")
        self._tracks |= keys
        for rec, dt in recording_time_steps(df).items():
            known = self._steps.get(rec, float("nan"))
            if math.isnan(known) or math.isnan(dt):
                self._steps[rec] = dt if math.isnan(known) else known
            elif abs(known - dt) > DT_RTOL * known:
                raise ValueError(f"non-uniform time step in recording {rec}: {dt} s and {known} s")

    def close(self) -> None:
        """Finish the file; a writer that saw no chunk writes nothing."""
        if self._parquet is not None:
            self._parquet.close()
            self._parquet = None

    def __enter__(self) -> TrackTableWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
