"""NGSIM I-80 car-following pairs (one follower row per frame) to the canonical table.

The input holds, per leader-follower pair that never changes lane, one row per 0.1 s
frame of the *follower* (``local_x``, ``local_y``, sizes, class, lane) with the leader
only as ``preceding_*`` columns: its longitudinal position, size and class, but no
lateral position. Conventions (see ``docs/data.md``):

* already metres; ``t = frame_id * 0.1 s`` (the ``time`` column restarts per pair and
  runs on across the pair's frame gaps, so it is not used).
* world frame as for NGSIM: ``x = local_y`` (direction of travel), ``y = -local_x``
  (positive to the left); ``local_y`` and ``preceding_local_y`` are front bumpers
  (``space_headway`` is front to front), so each centre is ``local_y - length / 2``.
* the leader's lateral position is not in the data: it is held at the follower's median
  ``y`` over the pair (same lane, straight ahead), so its ``vy`` and ``ay`` are zero.
* velocity, acceleration and heading of both vehicles are derived from the positions by
  :func:`citf_core.data.kinematics.fill_derived_kinematics`, as for every NGSIM source.
* one pair is one recording ``I80CF-<follower>-<leader>_p<platoon>`` (platoon: the
  smallest vehicle id among the pairs linked to it by shared vehicles); a gap in
  ``frame_id`` splits both tracks, which get ``vehicle_id = id * 100 + k`` (k = 0, 1, ...).

Only the follower's tracks may be targets of training windows: the leader's own leader is
not in the data, so its windows would show free flow where it really followed someone.
:func:`citf_core.data.car_following.follower_track_ids` reads the follower from the
recording name, and the sampler honours it.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from citf_core.data.car_following import TRACK_ID_FACTOR, platoons, recording_name
from citf_core.data.kinematics import fill_derived_kinematics
from citf_core.data.sources.base import TrackSource, require_columns
from citf_core.data.sources.ngsim import CLASS_NAMES, NGSIM_DT_S

I80CF_COLUMNS = (
    "pair_id", "vehicle_id", "frame_id", "local_x", "local_y", "v_length", "v_width",
    "v_class", "lane_id", "preceding", "preceding_local_y", "preceding_length",
    "preceding_width", "preceding_class",
)  # fmt: skip


class I80CarFollowingSource(TrackSource):
    """Adapter for the I-80 car-following pairs file (``.parquet`` or ``.csv``)."""

    format_name = "i80-carfollowing"

    def iter_tables(self, path: Path) -> Iterator[pd.DataFrame]:
        """One canonical table holding every pair of the file at ``path``."""
        raw = _read(Path(path))
        self.report.rows_in += len(raw)
        pairs = [pair for _, pair in raw.groupby("pair_id", sort=True)]
        ids = [(int(p["vehicle_id"].iloc[0]), int(p["preceding"].iloc[0])) for p in pairs]
        parts = [_pair_rows(p, n) for p, n in zip(pairs, platoons(ids), strict=True)]
        df = pd.concat(parts, ignore_index=True)
        tracks = df[["recording", "vehicle_id"]].drop_duplicates().shape[0]
        self.report.id_reuse_splits += tracks - 2 * len(parts)  # gap splits, as for NGSIM
        df = df.sort_values(["recording", "vehicle_id", "t"], kind="stable")
        yield self.finish(fill_derived_kinematics(df.reset_index(drop=True), NGSIM_DT_S))


def _read(path: Path) -> pd.DataFrame:
    try:
        raw = pd.read_csv(path) if path.suffix.lower() == ".csv" else pd.read_parquet(path)
    except (ValueError, OSError) as exc:  # pyarrow's errors derive from these
        raise ValueError(f"{path}: not a readable pairs table ({exc})") from exc
    require_columns(raw, I80CF_COLUMNS, str(path))
    if raw.empty:
        raise ValueError(f"{path}: no data rows")
    raw = raw[list(I80CF_COLUMNS)].astype({"pair_id": str})
    for col in I80CF_COLUMNS[1:]:
        if pd.api.types.is_numeric_dtype(raw[col]):
            continue
        try:  # the published file stores ids, classes and lanes as categories of digit strings
            raw[col] = pd.to_numeric(raw[col].astype(str))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: non-numeric value in column {col} ({exc})") from exc
    return raw


def _pair_rows(pair: pd.DataFrame, platoon: int) -> pd.DataFrame:
    """Follower and leader rows of one pair (kinematics zero, to be derived)."""
    name = str(pair["pair_id"].iloc[0])
    for col in ("vehicle_id", "preceding", "lane_id"):
        if pair[col].nunique() != 1:
            raise ValueError(f"pair {name}: {col} is not constant (the pair changes lane)")
    follower, leader = int(pair["vehicle_id"].iloc[0]), int(pair["preceding"].iloc[0])
    if follower == leader:
        raise ValueError(f"pair {name}: vehicle {follower} follows itself")
    pair = pair.sort_values("frame_id", kind="stable")
    segment = _segments(pair["frame_id"].to_numpy(dtype=np.int64), name)
    y_m = -pair["local_x"].to_numpy(dtype=np.float64)
    rows = [
        _vehicle_rows(pair, follower * TRACK_ID_FACTOR + segment, "local_y", "v_", y_m),
        _vehicle_rows(
            pair, leader * TRACK_ID_FACTOR + segment, "preceding_local_y", "preceding_",
            np.full_like(y_m, np.median(y_m)),
        ),
    ]  # fmt: skip
    df = pd.concat(rows, ignore_index=True)
    df["recording"] = recording_name(follower, leader, platoon)
    return df


def _segments(frame: np.ndarray, pair: str) -> np.ndarray:
    """Segment index k (N,) of each frame (N,), sorted: a gap in frame_id starts a new one."""
    step = np.diff(frame)
    if (step <= 0).any():
        raise ValueError(f"pair {pair}: frame {frame[1:][step <= 0][0]} repeats")
    segment = np.concatenate([[0], np.cumsum(step != 1)])
    if segment[-1] >= TRACK_ID_FACTOR:
        raise ValueError(f"pair {pair}: more than {TRACK_ID_FACTOR} gaps in frame_id")
    return segment


def _vehicle_rows(
    pair: pd.DataFrame, vehicle_id: np.ndarray, front: str, prefix: str, y_m: np.ndarray
) -> pd.DataFrame:
    """Canonical rows of the follower (``prefix`` "v_") or the leader ("preceding_").

    vehicle_id, y_m: (N,) per row of ``pair``; ``front`` names the front-bumper column (m).
    """
    length_m = pair[f"{prefix}length"].to_numpy(dtype=np.float64)
    cls = pair["v_class" if prefix == "v_" else "preceding_class"].astype(int)
    zeros = np.zeros(len(pair))
    return pd.DataFrame(
        {
            "recording": "", "t": pair["frame_id"].to_numpy(dtype=np.float64) * NGSIM_DT_S,
            "vehicle_id": vehicle_id,
            "x": pair[front].to_numpy(dtype=np.float64) - length_m / 2, "y": y_m,
            "vx": zeros, "vy": zeros, "ax": zeros, "ay": zeros, "heading": zeros,
            "length": length_m, "width": pair[f"{prefix}width"].to_numpy(dtype=np.float64),
            "lane_id": pd.array(pair["lane_id"].to_numpy(), dtype="Int64"),
            "vehicle_class": [CLASS_NAMES.get(c, f"class_{c}") for c in cls],
        }
    )  # fmt: skip
