"""Time headway to the leader in the same lane, from positions at one instant.

The leader of a vehicle is the nearest other vehicle ahead in its own frame (``dx > 0``
along its heading) that is within ``LATERAL_M`` sideways, heads within ``HEADING_RAD``
of it and, where both lane ids are known, has the same lane id. Time headway is the
front-to-front distance divided by the follower's speed (the NGSIM ``Time_Headway``
definition); it is defined only for followers at ``MOVING_MPS`` or faster with a leader
within ``MAX_GAP_M``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from citf_core.data.kinematics import wrap_angle

LATERAL_M = 1.8  # half a lane
HEADING_RAD = 0.5
MAX_GAP_M = 150.0
MOVING_MPS = 2.0
NEIGHBOURS = 16  # nearest candidates examined; a jam on 5 lanes has ~8 within the leader's gap
_FRAME_SEPARATION_M = 1e5


def time_headways_s(df: pd.DataFrame) -> np.ndarray:
    """Time headway (s) of every row that has a leader, shape ``(M,)``, ``M <= len(df)``."""
    if len(df) < 2:
        return np.zeros(0)
    keys = pd.MultiIndex.from_arrays([df["recording"], df["t"].round(3)])
    frame = pd.factorize(keys)[0].astype(np.float64)
    x, y, h = (df[c].to_numpy() for c in ("x", "y", "heading"))
    tree = cKDTree(np.c_[x, y, frame * _FRAME_SEPARATION_M])
    k = min(NEIGHBOURS + 1, len(df))
    _, idx = tree.query(
        np.c_[x, y, frame * _FRAME_SEPARATION_M], k=k, distance_upper_bound=MAX_GAP_M
    )
    valid = idx < len(df)
    j = np.where(valid, idx, 0)
    i = np.arange(len(df))[:, None]
    ex, ey = x[j] - x[i], y[j] - y[i]
    cos, sin = np.cos(h)[:, None], np.sin(h)[:, None]
    dx, dy = ex * cos + ey * sin, -ex * sin + ey * cos
    lane = df["lane_id"].astype("float64").to_numpy()
    same_lane = np.isnan(lane[i]) | np.isnan(lane[j]) | (lane[i] == lane[j])
    ok = valid & (j != i) & (dx > 0) & (np.abs(dy) < LATERAL_M) & same_lane
    ok &= np.abs(wrap_angle(h[j] - h[i])) < HEADING_RAD
    gap = np.where(ok, dx, np.inf)
    best = np.argmin(gap, axis=1)
    lead_dx = gap[np.arange(len(df)), best]
    lead = j[np.arange(len(df)), best]
    length = df["length"].to_numpy()
    speed = np.hypot(df["vx"].to_numpy(), df["vy"].to_numpy())
    has = np.isfinite(lead_dx) & (speed >= MOVING_MPS)
    front_to_front = lead_dx + (length[lead] - length) / 2
    return (front_to_front / np.maximum(speed, MOVING_MPS))[has]
