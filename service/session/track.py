"""One vehicle's state in a session: its last raw observation and a ring of grid steps.

Values on the grid are the 7 channels of :mod:`citf_core.sampling.recording`: x, y, vx,
vy, ax, ay (world frame, SI) and the *unwrapped* heading, so that resampling the last
observation and the new one with :func:`citf_core.sampling.grid.resample` gives the
numbers the offline pipeline gets from the whole track.
"""

from __future__ import annotations

import numpy as np

from citf_core.batch import N_BEHAVIOUR, N_SAFETY

N_FEATURES = N_SAFETY + N_BEHAVIOUR
GRID_CHANNELS = 7  # x, y, vx, vy, ax, ay, unwrapped heading
_NEVER = np.iinfo(np.int64).min
_ARRAYS = ("tick", "values", "features", "interpolated", "last_values")  # the mutable state


class VehicleTrack:
    """Last raw observation and the last ``history_steps`` grid steps of one vehicle.

    The ring holds, per slot ``k % H``: the grid index, values (7,), features (23,) and
    whether the step was filled across a gap (interpolated). Memory is O(H).
    """

    def __init__(self, history_steps: int) -> None:
        h = history_steps
        self.history_steps = h
        self.tick = np.full(h, _NEVER, dtype=np.int64)
        self.values = np.zeros((h, GRID_CHANNELS))
        self.features = np.zeros((h, N_FEATURES))
        self.interpolated = np.zeros(h, dtype=bool)
        self.last_t_s: float | None = None
        self.last_values = np.zeros(GRID_CHANNELS)
        self.last_heading_raw = float("nan")
        self.heading_correction_rad = 0.0
        self.last_tick: int | None = None  # last grid index emitted for this track
        self.velocity_known = False  # sent, or derivable from an earlier observation

    def copy(self) -> VehicleTrack:
        """An independent copy: a plan writes into it, the session's own stays as it was.
        Built from ``__dict__`` directly, cheaper than ``copy.copy``: it runs per vehicle
        and snapshot."""
        twin = object.__new__(VehicleTrack)
        state = self.__dict__.copy()
        for name in _ARRAYS:
            state[name] = state[name].copy()
        twin.__dict__ = state
        return twin

    def write(self, k: int, values: np.ndarray, features: np.ndarray, interpolated: bool) -> None:
        """Store grid step k: values (7,), features (23,)."""
        slot = k % self.history_steps
        self.tick[slot] = k
        self.values[slot] = values
        self.features[slot] = features
        self.interpolated[slot] = interpolated
        self.last_tick = k if self.last_tick is None else max(self.last_tick, k)

    def has(self, k: int) -> bool:
        """Whether grid step k is in the ring."""
        return bool(self.tick[k % self.history_steps] == k)

    def features_at(self, k: int) -> np.ndarray:
        """(23,) features of a stored step k."""
        return self.features[k % self.history_steps]

    def window(self, k_now: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Steps k_now-H+1 .. k_now: values (H, 7), features (H, 23), mask (H,), interp (H,).

        Unobserved steps are zero with mask False (:func:`windows` of this track alone).
        """
        values, features, mask, interp = windows([self], k_now)
        return values[0], features[0], mask[0], interp[0]

    def unwrap_heading(self, heading_rad: float) -> tuple[float, float]:
        """(unwrapped heading, new cumulative correction) of a new raw heading.

        Bit for bit what ``np.unwrap`` gives over the whole track: the same correction
        term, accumulated in the same order. NaN (heading not sent) resets the unwrapping.
        """
        prev = self.last_heading_raw
        if not np.isfinite(heading_rad):
            return float("nan"), 0.0
        if not np.isfinite(prev):
            return heading_rad, 0.0
        correction = self.heading_correction_rad + _unwrap_term(prev, heading_rad)
        return heading_rad + correction, correction

    def commit_observation(
        self,
        t_s: float,
        values: np.ndarray,
        heading_raw: float,
        correction: float,
        velocity_known: bool,
    ) -> None:
        """Remember the new raw observation: values (7,), raw heading and its correction."""
        self.velocity_known = velocity_known
        self.heading_correction_rad = correction
        self.last_t_s = t_s
        self.last_values = values.copy()
        self.last_heading_raw = heading_raw


def _unwrap_term(prev_rad: float, new_rad: float) -> float:
    """np.unwrap's ``ph_correct`` for one step (period 2 pi, discont pi)."""
    dd = new_rad - prev_rad
    ddmod = float(np.mod(dd + np.pi, 2 * np.pi)) + (-np.pi)
    if ddmod == -np.pi and dd > 0:
        ddmod = np.pi
    return 0.0 if abs(dd) < np.pi else ddmod - dd


def windows(
    tracks: list[VehicleTrack], k_now: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`VehicleTrack.window` of V tracks of one ring length H at once: values
    (V, H, 7), features (V, H, 23), mask (V, H), interp (V, H); one gather over the stacked
    rings instead of V small ones (it runs for every vehicle of a session each tick)."""
    h = tracks[0].history_steps
    ks = np.arange(k_now - h + 1, k_now + 1)
    slots = ks % h
    mask = np.stack([t.tick for t in tracks])[:, slots] == ks
    values = np.where(mask[..., None], np.stack([t.values for t in tracks])[:, slots], 0.0)
    features = np.where(mask[..., None], np.stack([t.features for t in tracks])[:, slots], 0.0)
    interp = np.stack([t.interpolated for t in tracks])[:, slots] & mask
    return values, features, mask, interp
