"""NGSIM trajectories CSV (US-101, I-80, Lankershim, Peachtree) to the canonical table.

Conventions (see ``docs/data.md``):

* feet to metres (x 0.3048) for positions and sizes; 10 Hz, ``t = Frame_ID * 0.1 s``.
* world frame: ``x = Local_Y`` (longitudinal, direction of travel), ``y = -Local_X``
  (lateral, positive to the *left*), so the frame is right-handed and heading ~ 0.
* ``Local_Y`` is the *front bumper*: the centre is ``Local_Y - v_Length / 2``;
  ``Local_X`` is already the lateral centre of the front.
* ``v_Vel``/``v_Acc`` are scalars along an unknown heading and known to disagree with
  the positions, so velocity, acceleration and heading are derived from the positions
  by :func:`citf_core.data.kinematics.derive_kinematics`, as for every position-only source.
* exact duplicate rows are dropped; a ``Vehicle_ID`` that is reused (a gap in
  ``Frame_ID`` or a change of ``Total_Frames``) becomes separate tracks with
  ``vehicle_id = Vehicle_ID * 100 + k``, k = 0, 1, ... in order of first frame.

Streaming: the file is read in chunks and partitioned by ``Vehicle_ID`` into temporary
Parquet buckets of about ``bucket_bytes``; each bucket then holds every row of its
vehicles, whatever the file's row order, and is converted on its own.
"""

from __future__ import annotations

import math
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from citf_core.data.kinematics import fill_derived_kinematics
from citf_core.data.sources.base import TrackSource, require_columns

NGSIM_COLUMNS = (
    "Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "Local_X", "Local_Y",
    "Global_X", "Global_Y", "v_Length", "v_Width", "v_Class", "v_Vel", "v_Acc",
    "Lane_ID", "Preceding", "Following", "Space_Headway", "Time_Headway",
)  # fmt: skip
FT_TO_M = 0.3048
NGSIM_DT_S = 0.1
CLASS_NAMES = {1: "motorcycle", 2: "car", 3: "truck"}
MAX_SEGMENTS = 100  # vehicle_id = Vehicle_ID * 100 + segment


class NgsimSource(TrackSource):
    """Adapter for the NGSIM trajectories CSV with its 18 named columns, in feet."""

    format_name = "ngsim"

    def __init__(
        self, progress: bool = False, chunk_rows: int = 500_000, bucket_bytes: int = 64 << 20
    ) -> None:
        super().__init__(progress)
        self.chunk_rows = chunk_rows
        self.bucket_bytes = bucket_bytes

    def iter_tables(self, path: Path) -> Iterator[pd.DataFrame]:
        """Canonical tables, one per bucket of vehicles, of the CSV at ``path``."""
        path = Path(path)
        n_buckets = max(1, math.ceil(path.stat().st_size / self.bucket_bytes))
        with tempfile.TemporaryDirectory(prefix="citf-ngsim-") as tmp:
            files = self._partition(path, Path(tmp), n_buckets)
            for file in tqdm(
                files, desc="ngsim tracks", file=sys.stderr, disable=not self.progress
            ):
                table = self._convert_bucket(pd.read_parquet(file), path.stem)
                if len(table):
                    yield table

    def _partition(self, path: Path, tmp: Path, n_buckets: int) -> list[Path]:
        writers: dict[int, pq.ParquetWriter] = {}
        reader = pd.read_csv(path, chunksize=self.chunk_rows, skipinitialspace=True)
        bar = tqdm(desc="ngsim read", unit="rows", file=sys.stderr, disable=not self.progress)
        try:
            for chunk in reader:
                require_columns(chunk, NGSIM_COLUMNS, str(path))
                chunk = _numeric(chunk[list(NGSIM_COLUMNS)], path)
                self.report.rows_in += len(chunk)
                bar.update(len(chunk))
                bucket = chunk["Vehicle_ID"].to_numpy() % n_buckets
                for b in np.unique(bucket):
                    table = pa.Table.from_pandas(chunk[bucket == b], preserve_index=False)
                    if b not in writers:
                        writers[b] = pq.ParquetWriter(tmp / f"bucket_{b:04d}.parquet", table.schema)
                    writers[b].write_table(table)
        finally:
            bar.close()
            for writer in writers.values():
                writer.close()
        if self.report.rows_in == 0:
            raise ValueError(f"{path}: no data rows")
        return [tmp / f"bucket_{b:04d}.parquet" for b in sorted(writers)]

    def _convert_bucket(self, raw: pd.DataFrame, recording: str) -> pd.DataFrame:
        n_raw = len(raw)
        raw = raw.drop_duplicates()
        self.report.exact_duplicates_dropped += n_raw - len(raw)
        raw = raw.sort_values(["Vehicle_ID", "Total_Frames", "Frame_ID"], kind="stable")
        conflict = raw.duplicated(["Vehicle_ID", "Total_Frames", "Frame_ID"])
        self.report.conflicting_rows_dropped += int(conflict.sum())
        raw = raw.loc[~conflict].reset_index(drop=True)
        vehicle_id = _split_reused_ids(raw)
        self.report.id_reuse_splits += int(
            pd.Series(vehicle_id).nunique() - raw["Vehicle_ID"].nunique()
        )
        df = _to_canonical(raw, vehicle_id, recording)
        df = df.sort_values(["vehicle_id", "t"], kind="stable").reset_index(drop=True)
        return self.finish(fill_derived_kinematics(df, NGSIM_DT_S))


def _numeric(chunk: pd.DataFrame, path: Path) -> pd.DataFrame:
    try:
        return chunk.apply(pd.to_numeric)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: non-numeric value in NGSIM columns ({exc})") from exc


def _split_reused_ids(raw: pd.DataFrame) -> np.ndarray:
    """Track ids, shape ``(N,)``, for rows sorted by (Vehicle_ID, Total_Frames, Frame_ID).

    A new track starts where the vehicle or ``Total_Frames`` changes or ``Frame_ID`` jumps;
    the k-th track of a ``Vehicle_ID`` (by first frame) gets ``Vehicle_ID * 100 + k``.
    """
    vid = raw["Vehicle_ID"].to_numpy(dtype=np.int64)
    total = raw["Total_Frames"].to_numpy()
    frame = raw["Frame_ID"].to_numpy(dtype=np.int64)
    new = np.ones(len(raw), dtype=bool)
    new[1:] = (vid[1:] != vid[:-1]) | (total[1:] != total[:-1]) | (np.diff(frame) != 1)
    segment = np.cumsum(new) - 1
    first = pd.DataFrame({"vid": vid, "segment": segment, "frame": frame})
    first = first.groupby("segment").agg(vid=("vid", "first"), frame=("frame", "min"))
    first = first.sort_values(["vid", "frame"])
    k = first.groupby("vid").cumcount().to_numpy()
    if len(k) and k.max() >= MAX_SEGMENTS:
        raise ValueError(f"a Vehicle_ID is reused more than {MAX_SEGMENTS} times")
    track = pd.Series(first["vid"].to_numpy() * MAX_SEGMENTS + k, index=first.index)
    return track.loc[segment].to_numpy(dtype=np.int64)


def _to_canonical(raw: pd.DataFrame, vehicle_id: np.ndarray, recording: str) -> pd.DataFrame:
    length_m = raw["v_Length"].to_numpy(dtype=np.float64) * FT_TO_M
    classes = raw["v_Class"].astype(int)
    zeros = np.zeros(len(raw))
    return pd.DataFrame(
        {
            "recording": recording,
            "t": raw["Frame_ID"].to_numpy(dtype=np.float64) * NGSIM_DT_S,
            "vehicle_id": vehicle_id,
            "x": raw["Local_Y"].to_numpy(dtype=np.float64) * FT_TO_M - length_m / 2,
            "y": -raw["Local_X"].to_numpy(dtype=np.float64) * FT_TO_M,
            "vx": zeros, "vy": zeros, "ax": zeros, "ay": zeros, "heading": zeros,
            "length": length_m,
            "width": raw["v_Width"].to_numpy(dtype=np.float64) * FT_TO_M,
            "lane_id": pd.array(raw["Lane_ID"].to_numpy(), dtype="Int64"),
            "vehicle_class": [CLASS_NAMES.get(c, f"class_{c}") for c in classes],
        }
    )  # fmt: skip
