"""The one way velocity, acceleration and heading are derived where a source lacks them.

Every loader that has only positions (NGSIM, noisy SUMO) calls :func:`derive_kinematics`;
none differentiates on its own. The rule is a Savitzky–Golay filter (local quadratic fit)
over a window of ``window_s`` seconds, differentiated once for velocity and twice for
acceleration. Positions themselves are left untouched: the table keeps what the source
measured, and a reader can always tell raw data from derived data.

Why Savitzky–Golay and 1 s: plain central differences of NGSIM positions (quantised to
0.1 ft and jittery) give accelerations of tens of m/s²; a 1 s quadratic fit keeps the
0.5–2 Hz content of real manoeuvres and suppresses the rest (Punzo et al., 2011, on NGSIM
noise). Tracks shorter than the window fall back to the longest odd window that fits,
and to first-order differences below three samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.signal import savgol_filter

DEFAULT_WINDOW_S = 1.0
# Below this speed the direction of motion is noise; heading is held from the last moving
# sample instead of taken from the velocity.
HEADING_MIN_SPEED_MPS = 0.5


@dataclass(frozen=True)
class Kinematics:
    """Derived motion of one track; every array has shape ``(T,)``."""

    vx_mps: np.ndarray
    vy_mps: np.ndarray
    ax_mps2: np.ndarray
    ay_mps2: np.ndarray

    def __post_init__(self) -> None:
        shapes = {a.shape for a in (self.vx_mps, self.vy_mps, self.ax_mps2, self.ay_mps2)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1:
            raise ValueError(f"kinematics arrays must share one 1-D shape, got {shapes}")


def derive_kinematics(
    x_m: np.ndarray, y_m: np.ndarray, dt_s: float, window_s: float = DEFAULT_WINDOW_S
) -> Kinematics:
    """Velocity and acceleration of one uniformly sampled track.

    ``x_m``, ``y_m``: positions, shape ``(T,)``, in m, sampled every ``dt_s`` seconds.
    Returns world-frame velocity (m/s) and acceleration (m/s²), each shape ``(T,)``.
    """
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x_m and y_m must be 1-D of equal length, got {x.shape}, {y.shape}")
    if dt_s <= 0:
        raise ValueError(f"dt_s must be positive, got {dt_s}")
    n = len(x)
    if n < 3:
        return _short_track(x, y, dt_s)
    window = _odd_window(window_s / dt_s, n)
    order = min(2, window - 1)

    def d(values: np.ndarray, deriv: int) -> np.ndarray:
        if deriv > order:
            return np.zeros_like(values)
        return savgol_filter(values, window, order, deriv=deriv, delta=dt_s, mode="interp")

    return Kinematics(d(x, 1), d(y, 1), d(x, 2), d(y, 2))


def _odd_window(samples: float, n: int) -> int:
    window = max(3, round(samples) | 1)
    if window > n:
        window = n if n % 2 == 1 else n - 1
    return window


def _short_track(x: np.ndarray, y: np.ndarray, dt_s: float) -> Kinematics:
    if len(x) == 2:
        vx = np.full(2, (x[1] - x[0]) / dt_s)
        vy = np.full(2, (y[1] - y[0]) / dt_s)
    else:
        vx = np.zeros_like(x)
        vy = np.zeros_like(y)
    return Kinematics(vx, vy, np.zeros_like(x), np.zeros_like(y))


def heading_from_velocity(
    vx_mps: np.ndarray, vy_mps: np.ndarray, default_rad: float = 0.0
) -> np.ndarray:
    """Heading in rad, shape ``(T,)``, from velocity of one track, shape ``(T,)`` each.

    Where the speed is below ``HEADING_MIN_SPEED_MPS`` the heading of the nearest earlier
    moving sample is held (the next later one before the first; ``default_rad`` if the
    track never moves), because a stopped vehicle keeps its yaw.
    """
    vx = np.asarray(vx_mps, dtype=np.float64)
    vy = np.asarray(vy_mps, dtype=np.float64)
    heading = np.arctan2(vy, vx)
    moving = np.hypot(vx, vy) >= HEADING_MIN_SPEED_MPS
    if not moving.any():
        return np.full(vx.shape, float(default_rad))
    idx = np.where(moving, np.arange(len(vx)), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.flatnonzero(moving)[0])
    return heading[idx]


def wrap_angle(angle_rad: np.ndarray) -> np.ndarray:
    """Angles mapped to (-pi, pi], same shape as the input."""
    wrapped = np.angle(np.exp(1j * np.asarray(angle_rad, dtype=np.float64)))
    return np.where(wrapped <= -np.pi, wrapped + 2 * np.pi, wrapped)


def track_bounds(recording: np.ndarray, vehicle_id: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` row ranges of the tracks of a table sorted by track, shape-free."""
    if len(vehicle_id) == 0:
        return []
    change = (recording[1:] != recording[:-1]) | (vehicle_id[1:] != vehicle_id[:-1])
    starts = np.concatenate([[0], np.flatnonzero(change) + 1])
    stops = np.concatenate([starts[1:], [len(vehicle_id)]])
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def fill_derived_kinematics(
    df: pd.DataFrame, dt_s: float, default_heading_rad: float = 0.0
) -> pd.DataFrame:
    """``df`` with ``vx, vy, ax, ay, heading`` derived from ``x, y`` track by track.

    ``df`` must be sorted by ``(recording, vehicle_id, t)`` and uniformly sampled every
    ``dt_s`` seconds; the returned frame is a copy with those five columns replaced.
    """
    out = df.copy()
    cols = {c: np.zeros(len(df)) for c in ("vx", "vy", "ax", "ay", "heading")}
    x = df["x"].to_numpy(dtype=np.float64)
    y = df["y"].to_numpy(dtype=np.float64)
    rec = df["recording"].to_numpy()
    vid = df["vehicle_id"].to_numpy()
    for start, stop in track_bounds(rec, vid):
        k = derive_kinematics(x[start:stop], y[start:stop], dt_s)
        cols["vx"][start:stop] = k.vx_mps
        cols["vy"][start:stop] = k.vy_mps
        cols["ax"][start:stop] = k.ax_mps2
        cols["ay"][start:stop] = k.ay_mps2
        cols["heading"][start:stop] = heading_from_velocity(k.vx_mps, k.vy_mps, default_heading_rad)
    for name, values in cols.items():
        out[name] = values
    return out
