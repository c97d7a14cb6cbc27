"""Kinematic prediction for a target without the model's history: constant turn rate and
velocity (CTRV; constant velocity at zero turn rate), with a spread along and across the
direction of motion that grows with the horizon as constant velocity's errors do on real
windows (``bench/kinematic_sigma.py`` measures it; docs/service.md gives the numbers).

Plain numpy, no torch: the service calls it per request for the targets the model cannot
predict yet. Shapes: B targets, F future steps, H history steps; world frame, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Below this speed the direction of motion is noise: the heading given, else no turn.
MIN_MOTION_SPEED_MPS = 1.0
# A turn rate is only estimated from velocities at least this fast (both ends).
MIN_TURN_SPEED_MPS = 2.0
# Road vehicles turn slower than this at speed; a larger estimate is clipped to it.
MAX_TURN_RATE_RADPS = 0.5


@dataclass(frozen=True)
class KinematicSigma:
    """Spread of a kinematic path: sigma(t)^2 = s0^2 + (g t)^2 + (c t^2)^2, in metres,
    along and across the direction of motion (offset, velocity error, acceleration)."""

    along0_m: float
    along_growth_mps: float
    along_curve_mps2: float
    across0_m: float
    across_growth_mps: float
    across_curve_mps2: float

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if self.along0_m <= 0 or self.across0_m <= 0:
            raise ValueError("along0_m and across0_m must be > 0 (a spread at every horizon)")

    def along_across_m(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """t_s (F,) seconds ahead -> (F,) sigma along, (F,) sigma across, metres."""
        t = np.asarray(t_s, dtype=np.float64)
        along = np.sqrt(
            self.along0_m**2
            + (self.along_growth_mps * t) ** 2
            + (self.along_curve_mps2 * t * t) ** 2
        )
        across = np.sqrt(
            self.across0_m**2
            + (self.across_growth_mps * t) ** 2
            + (self.across_curve_mps2 * t * t) ** 2
        )
        return along, across


# Fitted by bench/kinematic_sigma.py on the cross-validation windows of US-101 and
# Lankershim: per axis, the larger RMS error of constant velocity from the data's velocity
# and from a differenced one (docs/service.md, "Kinematic predictions").
DEFAULT_SIGMA = KinematicSigma(0.01, 0.53, 0.26, 0.01, 0.25, 0.095)


@dataclass(frozen=True)
class KinematicPaths:
    """B kinematic paths of F points: xy_m (B, F, 2) means, yaw_rad (B, F) direction of
    motion, sigma_x_m, sigma_y_m (B, F) world-axis spreads, rho (B, F) their correlation."""

    xy_m: np.ndarray
    yaw_rad: np.ndarray
    sigma_x_m: np.ndarray
    sigma_y_m: np.ndarray
    rho: np.ndarray

    def __post_init__(self) -> None:
        b, f = self.yaw_rad.shape
        if self.xy_m.shape != (b, f, 2):
            raise ValueError(f"xy_m must be ({b}, {f}, 2), got {self.xy_m.shape}")
        for name in ("sigma_x_m", "sigma_y_m", "rho"):
            if getattr(self, name).shape != (b, f):
                raise ValueError(f"{name} must be ({b}, {f}), got {getattr(self, name).shape}")


def motion_heading_rad(velocity_mps: np.ndarray, heading_rad: np.ndarray) -> np.ndarray:
    """(B,) direction of motion from velocity (B, 2); below MIN_MOTION_SPEED_MPS the given
    heading (B,) where finite (a standing car faces somewhere), else the velocity's."""
    speed = np.linalg.norm(velocity_mps, axis=-1)
    moving = np.arctan2(velocity_mps[:, 1], velocity_mps[:, 0])
    given = np.where(np.isfinite(heading_rad), heading_rad, moving)
    return np.where(speed >= MIN_MOTION_SPEED_MPS, moving, given)


def ctrv_paths(
    position_xy_m: np.ndarray,
    velocity_mps: np.ndarray,
    turn_rate_radps: np.ndarray,
    heading_rad: np.ndarray,
    t_s: np.ndarray,
    sigma: KinematicSigma = DEFAULT_SIGMA,
) -> KinematicPaths:
    """Paths of B targets at t_s (F,) seconds ahead, from position (B, 2), velocity (B, 2)
    and turn rate (B,) now: the speed is kept and the direction turns at the turn rate (at
    zero, mu = p + v t, physics.ConstantVelocity's mean). heading_rad (B,): the reported
    heading, NaN if unknown (orients a standing target's spread and yaw)."""
    t = np.asarray(t_s, dtype=np.float64)[None, :]  # (1, F)
    p = np.asarray(position_xy_m, dtype=np.float64)
    v = np.asarray(velocity_mps, dtype=np.float64)
    w = np.asarray(turn_rate_radps, dtype=np.float64)[:, None]
    speed = np.linalg.norm(v, axis=-1)[:, None]
    theta0 = np.arctan2(v[:, 1], v[:, 0])[:, None]
    yaw = theta0 + w * t
    straight = np.abs(w) < 1e-6
    safe_w = np.where(straight, 1.0, w)
    dx = np.where(straight, v[:, :1] * t, speed / safe_w * (np.sin(yaw) - np.sin(theta0)))
    dy = np.where(straight, v[:, 1:] * t, speed / safe_w * (np.cos(theta0) - np.cos(yaw)))
    xy = p[:, None, :] + np.stack([dx, dy], axis=-1)
    facing = motion_heading_rad(v, np.asarray(heading_rad, dtype=np.float64))[:, None] + w * t
    along, across = sigma.along_across_m(t[0])
    sx, sy, rho = world_spread(
        np.broadcast_to(along, facing.shape), np.broadcast_to(across, facing.shape), facing
    )
    return KinematicPaths(xy, facing, sx, sy, rho)


def world_spread(
    along_m: np.ndarray, across_m: np.ndarray, yaw_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axis spreads (sigma_x, sigma_y, rho) of a Gaussian with sigmas along / across the
    direction yaw_rad, all of one shape: Sigma_world = R diag(along^2, across^2) R^T."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    a2, c2 = along_m**2, across_m**2
    var_x = a2 * c * c + c2 * s * s
    var_y = a2 * s * s + c2 * c * c
    sx, sy = np.sqrt(var_x), np.sqrt(var_y)
    return sx, sy, (a2 - c2) * c * s / (sx * sy)


def turn_rate_radps(velocity_mps: np.ndarray, mask: np.ndarray, dt_s: float) -> np.ndarray:
    """(B,) turn rate from a history of velocities (B, H, 2) observed where mask (B, H):
    the change of direction between the first and the last observed step, over their
    time apart, clipped to MAX_TURN_RATE_RADPS; 0 with fewer than two steps or below
    MIN_TURN_SPEED_MPS at either end (too slow for the direction to mean a turn)."""
    b, h = mask.shape
    idx = np.arange(h)[None, :]
    first = np.where(mask, idx, h).min(axis=1)
    last = np.where(mask, idx, -1).max(axis=1)
    ok = last > first
    rows = np.arange(b)
    v0 = velocity_mps[rows, np.clip(first, 0, h - 1)]
    v1 = velocity_mps[rows, np.clip(last, 0, h - 1)]
    fast = (np.linalg.norm(v0, axis=-1) >= MIN_TURN_SPEED_MPS) & (
        np.linalg.norm(v1, axis=-1) >= MIN_TURN_SPEED_MPS
    )
    turn = np.arctan2(v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0], (v0 * v1).sum(axis=-1))
    span_s = np.maximum(last - first, 1) * dt_s
    rate = np.clip(turn / span_s, -MAX_TURN_RATE_RADPS, MAX_TURN_RATE_RADPS)
    return np.where(ok & fast, rate, 0.0)


def heading_frame_errors(
    pred_xy_m: np.ndarray, true_xy_m: np.ndarray, velocity_mps: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Errors (B, F) along and across the direction of velocity (B, 2) of predictions
    (B, F, 2) against truth (B, F, 2); a target slower than MIN_MOTION_SPEED_MPS uses
    the frame's x axis."""
    heading = motion_heading_rad(velocity_mps, np.zeros(len(velocity_mps)))
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    d = true_xy_m - pred_xy_m
    return d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c


def fit_sigma(t_s: np.ndarray, along_m: np.ndarray, across_m: np.ndarray) -> KinematicSigma:
    """The KinematicSigma whose sigma(t)^2 is the least-squares fit, with non-negative
    terms, of measured spreads along_m, across_m (F,) at t_s (F,) seconds."""
    along = _fit_axis(np.asarray(t_s, dtype=np.float64), np.asarray(along_m, dtype=np.float64))
    across = _fit_axis(np.asarray(t_s, dtype=np.float64), np.asarray(across_m, dtype=np.float64))
    return KinematicSigma(*along, *across)


def _fit_axis(t: np.ndarray, sigma_m: np.ndarray) -> tuple[float, float, float]:
    """(s0, g, c) with sigma^2 ~ s0^2 + g^2 t^2 + c^2 t^4: least squares on the squares,
    relative to each (the short horizons count as much as the long), with non-negative
    terms by dropping a negative one and refitting."""
    weight = 1.0 / sigma_m**2
    design = np.stack([np.ones_like(t), t**2, t**4], axis=1) * weight[:, None]
    target = sigma_m**2 * weight
    active = [0, 1, 2]
    while True:
        coef, *_ = np.linalg.lstsq(design[:, active], target, rcond=None)
        if (coef >= 0).all() or len(active) == 1:
            break
        active.pop(int(np.argmin(coef)))
    full = np.zeros(3)
    full[active] = np.clip(coef, 0.0, None)
    full[0] = max(full[0], 1e-4)  # a spread at t = 0 too (KinematicSigma needs s0 > 0)
    s0, g, c = np.sqrt(full)
    return float(s0), float(g), float(c)
