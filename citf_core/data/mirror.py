"""Mirror augmentation of the canonical table: the lateral axis flipped.

Traffic mirrored left to right is still traffic: a left lane change becomes a right one,
with the same speeds, gaps and interactions. It is done on the table, before the grid, so
the mirrored windows' features and labels come from the one sampler that makes all others.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from citf_core.data.kinematics import wrap_angle


def mirror_table(df: pd.DataFrame) -> pd.DataFrame:
    """The canonical table ``df`` mirrored about the world x axis (names unchanged: the
    sampler names the copy).

    ``y, vy, ay`` change sign and ``heading`` becomes ``-heading`` (wrapped to (-pi, pi]).
    Lanes are renumbered ``N + 1 - lane_id`` with N the largest lane id among the
    recording's tracks travelling the same way (sign of mean cos(heading)), so left and
    right swap and a lane id still changes only where the vehicle changes lane.
    """
    out = df.copy()
    for col in ("y", "vy", "ay"):
        out[col] = -df[col].to_numpy(dtype=np.float64)
    out["heading"] = wrap_angle(-df["heading"].to_numpy(dtype=np.float64))
    out["lane_id"] = _reversed_lanes(df)
    return out


def _reversed_lanes(df: pd.DataFrame) -> pd.Series:
    """``N + 1 - lane_id`` per row, N per (recording, direction of travel); <NA> stays."""
    cos = pd.Series(np.cos(df["heading"].to_numpy(dtype=np.float64)), index=df.index)
    track = [df["recording"], df["vehicle_id"]]
    forward = cos.groupby(track).transform("mean") >= 0
    lane = df["lane_id"].astype("Int64")
    widest = lane.groupby([df["recording"], forward]).transform("max")
    return (widest + 1 - lane).astype("Int64")
