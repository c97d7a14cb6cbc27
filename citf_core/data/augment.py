"""Smoothed and thinned copies of canonical tables: what an AV stack's perception hands on.

The recorded tracks are dense scenes of every vehicle, with the recording's own noise. An
AV stack sends its tracker's filtered states of the vehicles its sensors see: smoother
tracks and fewer neighbours. Both copies are made on the table, before the grid, so their
windows' features and labels come from the one sampler that makes all others.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
from scipy.signal import savgol_filter

from citf_core.data.table import SORT_KEYS

SMOOTH_WINDOW_S = 2.0  # Savitzky-Golay window: about what a tracker's filter averages over
MOVING_MPS = 1.0  # below this speed the fitted velocity's direction is noise: heading stays


def smooth_table(df: pd.DataFrame, window_s: float = SMOOTH_WINDOW_S) -> pd.DataFrame:
    """Every track spanning at least ``window_s`` refitted by a quadratic Savitzky-Golay
    filter over ``window_s``; v and a are the fit's derivatives, heading the direction of
    the fitted velocity where the vehicle moves. Shorter tracks are kept as they are."""
    out = df.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)
    t = out["t"].to_numpy(np.float64)
    columns = {c: out[c].to_numpy(np.float64).copy() for c in ("x", "y", "heading")}
    fitted = {c: out[c].to_numpy(np.float64).copy() for c in ("vx", "vy", "ax", "ay")}
    for rows in out.groupby(["recording", "vehicle_id"], sort=False).indices.values():
        if len(rows) < 3:
            continue
        dt_s = float(np.median(np.diff(t[rows])))
        window = round(window_s / dt_s) | 1  # odd, as the filter needs
        if len(rows) < window:
            continue
        for axis in ("x", "y"):
            raw = columns[axis][rows]
            columns[axis][rows] = savgol_filter(raw, window, 2)
            fitted[f"v{axis}"][rows] = savgol_filter(raw, window, 2, deriv=1, delta=dt_s)
            fitted[f"a{axis}"][rows] = savgol_filter(raw, window, 2, deriv=2, delta=dt_s)
        vx, vy = fitted["vx"][rows], fitted["vy"][rows]
        moving = np.hypot(vx, vy) > MOVING_MPS
        columns["heading"][rows] = np.where(moving, np.arctan2(vy, vx), columns["heading"][rows])
    for name, values in (columns | fitted).items():
        out[name] = values
    return out


def thin_table(df: pd.DataFrame, keep: float) -> pd.DataFrame:
    """The tracks of ``df`` each kept with probability ``keep``, by a hash of recording
    and vehicle (the same tracks whatever the order or the other recordings)."""
    if not 0 < keep < 1:
        raise ValueError(f"the share of vehicles kept must be in (0, 1), got {keep}")
    tracks = df[["recording", "vehicle_id"]].drop_duplicates()
    kept = [
        _unit(f"thin:{r}/{int(v)}") < keep
        for r, v in zip(tracks["recording"], tracks["vehicle_id"], strict=True)
    ]
    chosen = tracks[np.array(kept, dtype=bool)]
    return df.merge(chosen, on=["recording", "vehicle_id"]).reset_index(drop=True)


def _unit(key: str) -> float:
    """A number in [0, 1) fixed by ``key`` alone."""
    return int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big") / 2**64
