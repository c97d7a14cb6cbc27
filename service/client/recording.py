"""A recording as scene snapshots (every vehicle present at one time) and its own future."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Time stamps of one recording are float sums of its step: compare with a tolerance.
_T_EPS_S = 1e-6
FIELDS = ("x", "y", "vx", "vy", "heading", "length", "width")


@dataclass(frozen=True)
class Scene:
    """The vehicles of one time: ``rows`` index the recording's arrays."""

    t_s: float
    rows: np.ndarray  # (V,) int


@dataclass(frozen=True)
class Recording:
    """One recording's rows (R,): time in s, vehicle id, SI world-frame kinematics and size.

    ``columns`` maps each name of :data:`FIELDS` to an (R,) float array. Tracks are
    reconstructed per vehicle id, ordered by time, to score predictions against the
    recording's own future.
    """

    name: str
    t_s: np.ndarray  # (R,) float64
    vehicle_id: np.ndarray  # (R,) int64
    columns: dict[str, np.ndarray]
    _tracks: dict[int, tuple[np.ndarray, np.ndarray]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if self.t_s.shape != (n,) or self.vehicle_id.shape != (n,):
            raise ValueError("t_s and vehicle_id must be arrays of one shape (R,)")
        bad = [k for k in FIELDS if k not in self.columns or np.shape(self.columns[k]) != (n,)]
        if bad:
            raise ValueError(f"columns {', '.join(bad)} missing or not of shape ({n},)")
        if n == 0:
            raise ValueError(f"recording {self.name!r} has no rows")
        tracks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        order = np.lexsort((self.t_s, self.vehicle_id))
        ids = self.vehicle_id[order]
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        for rows in np.split(order, starts[1:]):
            xy = np.stack([self.columns["x"][rows], self.columns["y"][rows]], axis=1)
            tracks[int(self.vehicle_id[rows[0]])] = (self.t_s[rows], xy)
        object.__setattr__(self, "_tracks", tracks)

    @property
    def duration_s(self) -> float:
        return float(self.t_s.max() - self.t_s.min())

    def scenes(
        self, rate_hz: float | None = None, start_s: float = 0.0, duration_s: float | None = None
    ) -> list[Scene]:
        """Snapshots from ``start_s`` after the first time, at most ``rate_hz`` per second."""
        t0 = float(self.t_s.min()) + start_s
        t_end = np.inf if duration_s is None else t0 + duration_s
        order = np.argsort(self.t_s, kind="stable")
        times = self.t_s[order]
        bounds = np.flatnonzero(np.r_[True, np.diff(times) > _T_EPS_S, True])
        scenes, next_t = [], t0 - _T_EPS_S
        for a, b in itertools.pairwise(bounds):
            t = float(times[a])
            if t < next_t or t > t_end + _T_EPS_S:
                continue
            scenes.append(Scene(t, order[a:b]))
            next_t = t + (1.0 / rate_hz if rate_hz else 0.0) - _T_EPS_S
        return scenes

    def vehicles(self, scene: Scene) -> list[dict[str, Any]]:
        """The scene as the API's ``vehicles`` list (JSON-ready dicts)."""
        cols = {k: self.columns[k][scene.rows] for k in FIELDS}
        ids = self.vehicle_id[scene.rows]
        out = []
        for i in range(len(scene.rows)):
            vehicle: dict[str, Any] = {"id": int(ids[i])}
            vehicle.update({k: float(cols[k][i]) for k in FIELDS})
            for size in ("length", "width"):  # some sources (SUMO FCD) carry no sizes
                if not vehicle[size] > 0:
                    del vehicle[size]
            out.append(vehicle)
        return out

    def future_xy(self, vehicle_id: int, times_s: np.ndarray) -> np.ndarray | None:
        """(P, 2) positions at ``times_s`` (P,), or None where the track does not cover them."""
        track = self._tracks.get(vehicle_id)
        if track is None or len(times_s) == 0:
            return None
        t, xy = track
        if times_s[0] < t[0] - _T_EPS_S or times_s[-1] > t[-1] + _T_EPS_S:
            return None
        return np.stack([np.interp(times_s, t, xy[:, 0]), np.interp(times_s, t, xy[:, 1])], 1)
