"""Resampling a canonical table to another rate (e.g. highD 25 Hz to the 10 Hz of NGSIM)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from citf_core.data.kinematics import track_bounds, wrap_angle
from citf_core.data.table import coerce_track_table, sort_track_table

_LINEAR = ("x", "y", "vx", "vy", "ax", "ay")
# Grid times are k / hz; a sample within this fraction of a step of the track's ends
# still counts as inside, so rounding in t does not cost a track its first or last point.
_EDGE_TOL = 1e-6


def resample_track_table(df: pd.DataFrame, hz: float) -> pd.DataFrame:
    """``df`` resampled to ``hz`` on the grid ``t = k / hz`` inside each track's span.

    Positions, velocities and accelerations are interpolated linearly, the heading
    linearly on its unwrapped angle, and ``lane_id`` is taken from the latest source
    sample at or before each new time (a lane change happens at one instant). Input and
    output are canonical tables; tracks too short to hold a grid point disappear.
    """
    if not hz > 0:
        raise ValueError(f"hz must be positive, got {hz}")
    df = sort_track_table(coerce_track_table(df))
    parts = [
        _resample_track(df.iloc[start:stop], hz)
        for start, stop in track_bounds(df["recording"].to_numpy(), df["vehicle_id"].to_numpy())
    ]
    parts = [p for p in parts if len(p)]
    if not parts:
        return df.iloc[0:0]
    return coerce_track_table(pd.concat(parts, ignore_index=True))


def _resample_track(track: pd.DataFrame, hz: float) -> pd.DataFrame:
    t = track["t"].to_numpy()
    k0 = int(np.ceil(t[0] * hz - _EDGE_TOL))
    k1 = int(np.floor(t[-1] * hz + _EDGE_TOL))
    t_new = np.arange(k0, k1 + 1, dtype=np.float64) / hz
    out: dict[str, object] = {"t": t_new}
    for col in _LINEAR:
        out[col] = np.interp(t_new, t, track[col].to_numpy())
    out["heading"] = wrap_angle(np.interp(t_new, t, np.unwrap(track["heading"].to_numpy())))
    before = np.clip(np.searchsorted(t, t_new + _EDGE_TOL / hz, side="right") - 1, 0, len(t) - 1)
    out["lane_id"] = track["lane_id"].array[before]
    first = track.iloc[0]
    for col in ("recording", "vehicle_id", "length", "width", "vehicle_class"):
        out[col] = np.repeat(first[col], len(t_new))
    return pd.DataFrame(out)
