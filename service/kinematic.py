"""Kinematic answers for targets the model cannot predict yet (under 3 s of history).

The state is each track's last raw observation (the snapshot's own: position, sent or
derived velocity, sent heading); the paths come from citf_core.model.kinematic. A target
whose velocity is not known yet (seen once, without vx, vy) stays pending.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from citf_core.model.kinematic import ctrv_paths
from service.session import Session, VehicleId

PathRenderer = Callable[[np.ndarray], list[Any]]


@dataclass(frozen=True)
class KinematicTargets:
    """K targets answered kinematically: ids, position_xy_m (K, 2), velocity_mps (K, 2),
    heading_rad (K,) (NaN: not sent) at the snapshot's time; ``pending``: no answer."""

    ids: list[VehicleId]
    position_xy_m: np.ndarray
    velocity_mps: np.ndarray
    heading_rad: np.ndarray
    pending: list[VehicleId]


def kinematic_targets(session: Session, candidates: Sequence[VehicleId]) -> KinematicTargets:
    """The candidates (ids of the snapshot, not ready for the model) whose velocity is
    known, with their state now; read from the session's tracks (hold the store's lock)."""
    ids, rows, pending = [], [], []
    for vid in candidates:
        track = session.tracks.get(vid)
        if track is None or not track.velocity_known:
            pending.append(vid)
            continue
        values = track.last_values
        if not np.isfinite(values[0:4]).all():
            pending.append(vid)
            continue
        ids.append(vid)
        rows.append([values[0], values[1], values[2], values[3], track.last_heading_raw])
    table = np.array(rows, dtype=np.float64).reshape(len(rows), 5)
    return KinematicTargets(ids, table[:, 0:2], table[:, 2:4], table[:, 4], pending)


def kinematic_objects(
    targets: KinematicTargets,
    restarted: set[object],
    dt_s: float,
    future_steps: int,
    render: PathRenderer,
) -> list[dict[str, Any]]:
    """One PredictedObject dict per kinematic target: one path of ``future_steps`` points
    at j * dt_s after the snapshot, confidence 1, maneuvers unknown (null)."""
    if not targets.ids:
        return []
    t_s = np.arange(1, future_steps + 1) * dt_s
    k = len(targets.ids)
    paths = ctrv_paths(
        targets.position_xy_m, targets.velocity_mps, np.zeros(k), targets.heading_rad, t_s
    )
    columns = [np.broadcast_to(t_s, (k, future_steps)), paths.xy_m[..., 0], paths.xy_m[..., 1]]
    table = np.stack([*columns, paths.sigma_x_m, paths.sigma_y_m, paths.rho], axis=-1)
    rendered = render(np.ascontiguousarray(table))
    return [
        {
            "object_id": vid,
            "source": "kinematic",
            "maneuver_probabilities": None,
            "predicted_paths": [
                {
                    "confidence": 1.0,
                    "lateral": None,
                    "longitudinal": None,
                    "time_step": dt_s,
                    "path": rendered[i],
                }
            ],
            "flags": {"interpolated": False, "track_restarted": vid in restarted},
        }
        for i, vid in enumerate(targets.ids)
    ]
