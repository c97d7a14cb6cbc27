"""highD (``NN_tracks.csv``, ``NN_tracksMeta.csv``, ``NN_recordingMeta.csv``) to the table.

Conventions (see ``docs/data.md``):

* highD ``x, y`` is the *top-left corner* of the box in image-aligned metres, with the
  y axis pointing *down*; ``width`` is the extent along x (the vehicle length) and
  ``height`` the extent along y (the vehicle width). The centre is
  ``(x + width / 2, y + height / 2)``.
* World frame: ``x`` as in highD, ``y = -y_highD`` (and ``vy, ay`` negated) so the frame
  is right-handed with y up and headings counter-clockwise. Directions are *not* flipped:
  drivingDirection 1 (upper lanes) moves to -x (heading ~ pi), 2 (lower lanes) to +x
  (heading ~ 0). Both roads stay in one physical frame so that a target-centric sampler
  sees each vehicle's true neighbours.
* Velocity and acceleration come from highD; the heading from the velocity, held while
  stopped (pi or 0 by direction if a track never moves).
* ``t = frame / frameRate`` (25 Hz in highD); resampling is separate
  (:func:`citf_core.data.resample.resample_track_table`, ``--hz``).
* ``laneId`` counts the intervals between the lane markings from the top of the image
  (upper road ``2 .. n_u + 1``, the median ``n_u + 2``, lower road ``n_u + 3 ..``).
  It is renumbered to the canonical lane 1 = leftmost in the direction of travel, i.e.
  next to the median: upper ``n_u + 2 - laneId``, lower ``laneId - (n_u + 2)``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from citf_core.data.kinematics import heading_from_velocity, track_bounds
from citf_core.data.sources.base import TrackSource, require_columns

TRACK_COLUMNS = (
    "frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity",
    "xAcceleration", "yAcceleration", "laneId",
)  # fmt: skip
META_COLUMNS = ("id", "width", "height", "class", "drivingDirection")
RECORDING_COLUMNS = ("id", "frameRate", "upperLaneMarkings", "lowerLaneMarkings")


def meta_paths(tracks_csv: Path) -> tuple[Path, Path]:
    """``(NN_tracksMeta.csv, NN_recordingMeta.csv)`` beside ``NN_tracks.csv``."""
    name = tracks_csv.name
    if not name.endswith("_tracks.csv"):
        raise ValueError(f"{tracks_csv}: expected a highD file named NN_tracks.csv")
    prefix = name[: -len("_tracks.csv")]
    return (
        tracks_csv.with_name(f"{prefix}_tracksMeta.csv"),
        tracks_csv.with_name(f"{prefix}_recordingMeta.csv"),
    )


class HighdSource(TrackSource):
    """Adapter for one highD recording, given the path of its ``NN_tracks.csv``."""

    format_name = "highd"

    def iter_tables(self, path: Path) -> Iterator[pd.DataFrame]:
        """One canonical table for the recording of ``path`` (a few tens of MB)."""
        path = Path(path)
        meta_path, rec_path = meta_paths(path)
        for p in (path, meta_path, rec_path):
            if not p.exists():
                raise ValueError(f"{p}: highD file not found")
        tracks = pd.read_csv(path)
        meta = pd.read_csv(meta_path)
        rec = pd.read_csv(rec_path)
        require_columns(tracks, TRACK_COLUMNS, str(path))
        require_columns(meta, META_COLUMNS, str(meta_path))
        require_columns(rec, RECORDING_COLUMNS, str(rec_path))
        if len(tracks) == 0:
            raise ValueError(f"{path}: no data rows")
        self.report.rows_in += len(tracks)
        yield self.finish(_to_canonical(tracks, meta, rec.iloc[0]))


def _to_canonical(tracks: pd.DataFrame, meta: pd.DataFrame, rec: pd.Series) -> pd.DataFrame:
    meta = meta.loc[:, list(META_COLUMNS)].rename(
        columns={"width": "meta_length", "height": "meta_width"}
    )
    df = tracks.merge(meta, on="id", how="left", validate="many_to_one")
    if df["drivingDirection"].isna().any():
        vid = int(df.loc[df["drivingDirection"].isna(), "id"].iloc[0])
        raise ValueError(f"highD track {vid} has no row in tracksMeta")
    df = df.sort_values(["id", "frame"], kind="stable").reset_index(drop=True)
    direction = df["drivingDirection"].to_numpy(dtype=np.int64)
    if not np.isin(direction, (1, 2)).all():
        raise ValueError(f"highD drivingDirection must be 1 or 2, got {sorted(set(direction))}")
    vx = df["xVelocity"].to_numpy(dtype=np.float64)
    vy = -df["yVelocity"].to_numpy(dtype=np.float64)
    out = pd.DataFrame(
        {
            "recording": f"highd_{int(rec['id']):02d}",
            "t": df["frame"].to_numpy(dtype=np.float64) / float(rec["frameRate"]),
            "vehicle_id": df["id"].to_numpy(dtype=np.int64),
            "x": df["x"].to_numpy(dtype=np.float64) + df["width"].to_numpy() / 2,
            "y": -(df["y"].to_numpy(dtype=np.float64) + df["height"].to_numpy() / 2),
            "vx": vx,
            "vy": vy,
            "ax": df["xAcceleration"].to_numpy(dtype=np.float64),
            "ay": -df["yAcceleration"].to_numpy(dtype=np.float64),
            "heading": _headings(df, vx, vy, direction),
            "length": df["width"].to_numpy(dtype=np.float64),
            "width": df["height"].to_numpy(dtype=np.float64),
            "lane_id": canonical_lanes(df["laneId"].to_numpy(), direction, rec),
            "vehicle_class": df["class"].astype(str).str.lower().to_numpy(),
        }
    )
    return out


def _headings(
    df: pd.DataFrame, vx: np.ndarray, vy: np.ndarray, direction: np.ndarray
) -> np.ndarray:
    heading = np.zeros(len(df))
    ids = df["id"].to_numpy()
    for start, stop in track_bounds(np.zeros(len(ids)), ids):
        default = np.pi if direction[start] == 1 else 0.0
        heading[start:stop] = heading_from_velocity(vx[start:stop], vy[start:stop], default)
    return heading


def canonical_lanes(lane_id: np.ndarray, direction: np.ndarray, rec: pd.Series) -> np.ndarray:
    """Canonical lane (1 = leftmost in travel direction), shape ``(N,)``, from highD laneId.

    ``lane_id``, ``direction``: shape ``(N,)``; ``rec`` is the recordingMeta row. Raises
    ``ValueError`` for a laneId that is not a lane of the vehicle's road.
    """
    n_upper = len(str(rec["upperLaneMarkings"]).split(";")) - 1
    n_lower = len(str(rec["lowerLaneMarkings"]).split(";")) - 1
    lane = np.asarray(lane_id, dtype=np.int64)
    out = np.where(direction == 1, n_upper + 2 - lane, lane - (n_upper + 2))
    limit = np.where(direction == 1, n_upper, n_lower)
    bad = (out < 1) | (out > limit)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"highD laneId {lane[i]} is not a lane of drivingDirection {direction[i]} "
            f"({n_upper} upper and {n_lower} lower lanes in recordingMeta)"
        )
    return out
