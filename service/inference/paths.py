"""Model output (target frame, at the grid tick) -> world-frame paths after the snapshot.

The model predicts t_k + j * dt (j = 1..F) from the latest grid tick t_k <= t. A path
point at t + j * dt is therefore the prediction at fractional step j + w, w = (t - t_k)
/ dt in [0, 1): linear interpolation between steps j and j + 1 (the last step is
extrapolated from the last two), for means, standard deviations and correlations alike.
On the grid (w = 0) the model's numbers come out unchanged. Covariances are then rotated
into the world frame: Sigma_world = R Sigma R^T.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from citf_core.sampling.frame import to_world_frame

_MIN_SIGMA_M = 1e-6
_MAX_RHO = 1.0 - 1e-6


@dataclass(frozen=True)
class WorldPaths:
    """B targets, M modes, F steps in the world frame: xy_m (B, M, F, 2), sigma_x_m,
    sigma_y_m, rho (B, M, F)."""

    xy_m: np.ndarray
    sigma_x_m: np.ndarray
    sigma_y_m: np.ndarray
    rho: np.ndarray


def shift_steps(values: np.ndarray, w: float) -> np.ndarray:
    """(..., F, C) values at steps 1..F -> values at steps 1+w .. F+w (0 <= w < 1)."""
    if w == 0.0:
        return values
    nxt = np.concatenate([values[..., 1:, :], 2 * values[..., -1:, :] - values[..., -2:-1, :]], -2)
    return values + w * (nxt - values)


def world_paths(
    mu_m: np.ndarray,
    sigma_m: np.ndarray,
    rho: np.ndarray,
    origin_xy_m: np.ndarray,
    heading_rad: np.ndarray,
    offset_s: float,
    dt_s: float,
) -> WorldPaths:
    """mu_m, sigma_m (B, M, F, 2) and rho (B, M, F) in target frames -> WorldPaths.

    origin_xy_m (B, 2), heading_rad (B,): each target frame's world pose. offset_s: the
    snapshot's time after the tick the prediction was made at.
    """
    w = float(min(max(offset_s / dt_s, 0.0), 1.0))
    mu = shift_steps(mu_m.astype(np.float64), w)
    sig = np.maximum(shift_steps(sigma_m.astype(np.float64), w), _MIN_SIGMA_M)
    r = np.clip(shift_steps(rho.astype(np.float64)[..., None], w)[..., 0], -_MAX_RHO, _MAX_RHO)
    b, m, f, _ = mu.shape
    xy = to_world_frame(mu.reshape(b, m * f, 2), origin_xy_m, heading_rad).reshape(mu.shape)
    xx, yy, xy_cov = _rotate_covariance(sig[..., 0], sig[..., 1], r, heading_rad)
    sx_w, sy_w = np.sqrt(xx), np.sqrt(yy)
    rho_w = np.clip(xy_cov / (sx_w * sy_w), -_MAX_RHO, _MAX_RHO)
    return WorldPaths(xy, sx_w, sy_w, rho_w)


def _rotate_covariance(
    sx: np.ndarray, sy: np.ndarray, rho: np.ndarray, heading_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R Sigma R^T written out, R the rotation by +heading (target frame -> world):
    sx, sy, rho (B, M, F), heading (B,) -> var_x, var_y, cov_xy (B, M, F). Elementwise,
    instead of 6,750 stacked 2 x 2 products per response."""
    c = np.cos(heading_rad)[:, None, None]
    s = np.sin(heading_rad)[:, None, None]
    a2, b2, ab = sx * sx, sy * sy, rho * sx * sy
    cc, ss, cs = c * c, s * s, c * s
    var_x = cc * a2 - 2.0 * cs * ab + ss * b2
    var_y = ss * a2 + 2.0 * cs * ab + cc * b2
    cov_xy = cs * (a2 - b2) + (cc - ss) * ab
    return var_x, var_y, cov_xy
