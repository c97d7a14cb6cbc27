"""One recording of the canonical track table on the model's grid, as numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from citf_core.data.car_following import follower_track_ids
from citf_core.sampling.grid import EDGE_TOL, resample

GRID_CHANNELS = 7  # x, y, vx, vy, ax, ay, unwrapped heading


@dataclass(frozen=True)
class GridRecording:
    """All tracks of one recording resampled to t = k * dt, one row per (vehicle, k).

    Rows are sorted by (vehicle, k); each track is contiguous in k.
    vehicle_id: (R,) int64. k: (R,) int64 grid index. kinematics: (R, 6) world frame.
    heading_rad: (R,). lane: (R,) float lane id, NaN where unknown.
    target_ids: (N,) int64 the vehicles that may be targets of windows, None for all; the
    others are still neighbours and count in the scene's features.
    """

    name: str
    dt_s: float
    vehicle_id: np.ndarray
    k: np.ndarray
    kinematics: np.ndarray
    heading_rad: np.ndarray
    lane: np.ndarray
    target_ids: np.ndarray | None = None

    @property
    def size(self) -> int:
        return int(self.k.size)


def grid_recording(
    name: str,
    t_s: np.ndarray,
    vehicle_id: np.ndarray,
    kinematics: np.ndarray,
    heading_rad: np.ndarray,
    lane: np.ndarray,
    dt_s: float,
) -> GridRecording:
    """Resample the rows of one recording (any order) onto the grid.

    t_s, vehicle_id, heading_rad, lane: (R,). kinematics: (R, 6) x, y, vx, vy, ax, ay.
    Kinematics and the unwrapped heading are interpolated linearly; the lane id is the
    one of the latest source sample at or before each grid time.
    """
    order = np.lexsort((t_s, vehicle_id))
    t_s, vehicle_id = t_s[order], vehicle_id[order]
    values = np.concatenate([kinematics[order], heading_rad[order, None]], axis=1)
    lane = lane[order]
    bounds = np.flatnonzero(np.diff(vehicle_id)) + 1
    parts: list[tuple[np.ndarray, ...]] = []
    for start, stop in zip(np.r_[0, bounds], np.r_[bounds, t_s.size], strict=True):
        if stop == start:
            continue
        t, v = t_s[start:stop], values[start:stop].copy()
        v[:, 6] = np.unwrap(v[:, 6])
        k, vals = resample(t, v, dt_s)
        before = np.searchsorted(t, k * dt_s + EDGE_TOL * dt_s, side="right") - 1
        lanes = lane[start:stop][np.clip(before, 0, t.size - 1)]
        parts.append((np.full(k.size, vehicle_id[start]), k, vals, lanes))
    if not parts:
        empty = np.zeros(0, dtype=np.int64)
        return GridRecording(name, dt_s, empty, empty, np.zeros((0, 6)), np.zeros(0), np.zeros(0))
    ids, ks, vals, lanes = (np.concatenate(p) for p in zip(*parts, strict=True))
    heading = np.angle(np.exp(1j * vals[:, 6]))  # wrap back to (-pi, pi]
    return GridRecording(
        name, dt_s, ids.astype(np.int64), ks, vals[:, :6], heading, lanes.astype(np.float64)
    )


def grid_recording_of_table(name: str, df: Any, dt_s: float) -> GridRecording:
    """:func:`grid_recording` of the rows of one recording of a canonical table (DataFrame).

    A car-following recording (named by :mod:`citf_core.data.car_following`) may have only
    its follower as a target.
    """
    rec = grid_recording(
        name,
        df["t"].to_numpy(np.float64),
        df["vehicle_id"].to_numpy(np.int64),
        df[["x", "y", "vx", "vy", "ax", "ay"]].to_numpy(np.float64),
        df["heading"].to_numpy(np.float64),
        df["lane_id"].astype("Float64").to_numpy(np.float64, na_value=np.nan),
        dt_s,
    )
    return replace(rec, target_ids=follower_track_ids(name, rec.vehicle_id))
