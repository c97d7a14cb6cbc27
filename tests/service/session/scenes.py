"""Small hand-made scenes for the session tests (no data files needed)."""

from __future__ import annotations

import numpy as np

from service.session import Observation, Snapshot


def highway(n_vehicles: int = 4, seconds: float = 5.0, hz: float = 10.0) -> list[Snapshot]:
    """Vehicles in two lanes at different speeds, with a gentle weave, sampled at ``hz``."""
    snaps = []
    for f in range(round(seconds * hz) + 1):
        t = f / hz
        obs = []
        for i in range(n_vehicles):
            speed = 20.0 + 2.0 * i
            x = 8.0 * i + speed * t + 0.5 * 0.3 * t * t
            y = 3.5 * (i % 2) + 0.4 * np.sin(0.5 * t + i)
            vy = 0.2 * np.cos(0.5 * t + i)
            obs.append(
                Observation(i, x, y, speed + 0.3 * t, vy, 0.3, -0.1 * np.sin(0.5 * t + i), 0.01)
            )
        snaps.append(Snapshot(t, tuple(obs)))
    return snaps


def without(snapshot: Snapshot, vehicle_id: int) -> Snapshot:
    """The snapshot with one vehicle removed."""
    kept = tuple(o for o in snapshot.vehicles if o.vehicle_id != vehicle_id)
    return Snapshot(snapshot.timestamp_s, kept)
