"""The target-centric frame: origin at the target's current position, x along its heading."""

from __future__ import annotations

import numpy as np

# Below this displacement over the history the path says nothing about the heading.
MIN_DISPLACEMENT_M = 0.5


def filled_history_xy(history_xy_m: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(V, H, 2) positions with each vehicle's unobserved steps (mask (V, H) False; the
    current step, last, is observed) set to its first observed one, so a vehicle seen for
    part of the history counts its displacement from where it was first seen."""
    first = np.argmax(mask, axis=1)
    start = history_xy_m[np.arange(history_xy_m.shape[0]), first][:, None]
    return np.where(mask[..., None], history_xy_m, start)


def target_heading(
    history_xy_m: np.ndarray,
    velocity_mps: np.ndarray,
    given_heading_rad: np.ndarray,
    min_speed_mps: float,
) -> np.ndarray:
    """(B,) world heading of each target's frame.

    history_xy_m: (B, H, 2) observed positions (current last). velocity_mps: (B, 2) at the
    current step. given_heading_rad: (B,) heading reported by the source, NaN if unknown.
    From the velocity when moving; when nearly stopped from the displacement over the
    history; else the given heading; else 0.
    """
    speed = np.hypot(velocity_mps[:, 0], velocity_mps[:, 1])
    disp = history_xy_m[:, -1] - history_xy_m[:, 0]
    moved = np.hypot(disp[:, 0], disp[:, 1])
    fallback = np.where(np.isfinite(given_heading_rad), given_heading_rad, 0.0)
    from_path = np.where(moved >= MIN_DISPLACEMENT_M, np.arctan2(disp[:, 1], disp[:, 0]), fallback)
    return np.where(
        speed >= min_speed_mps, np.arctan2(velocity_mps[:, 1], velocity_mps[:, 0]), from_path
    )


def rotation(heading_rad: np.ndarray) -> np.ndarray:
    """(B, 2, 2) matrices taking world vectors into each target frame (rotate by -heading)."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


def to_target_frame(
    xy_m: np.ndarray, origin_xy_m: np.ndarray, rot: np.ndarray, is_position: bool
) -> np.ndarray:
    """(B, ..., 2) world points or vectors -> target frame; origin (B, 2), rot (B, 2, 2)."""
    shape = (xy_m.shape[0],) + (1,) * (xy_m.ndim - 2) + (2,)
    local = xy_m - origin_xy_m.reshape(shape) if is_position else xy_m
    return _rotate(rot, local)


def _rotate(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """rot (B, 2, 2) applied to v (B, ..., 2): out_i = rot_i0 v_0 + rot_i1 v_1.

    Written out rather than as einsum, whose overhead dominates at the service's sizes
    (30, 9, 16, 2): four element-wise products are cheaper.
    """
    r = rot.reshape((rot.shape[0],) + (1,) * (v.ndim - 2) + (2, 2))
    x, y = v[..., 0], v[..., 1]
    out = np.empty(np.broadcast_shapes(v.shape, r.shape[:-1]), dtype=np.result_type(rot, v))
    out[..., 0] = r[..., 0, 0] * x + r[..., 0, 1] * y
    out[..., 1] = r[..., 1, 0] * x + r[..., 1, 1] * y
    return out


def to_world_frame(
    xy_m: np.ndarray, origin_xy_m: np.ndarray, heading_rad: np.ndarray
) -> np.ndarray:
    """(B, ..., 2) target-frame points -> world; the inverse of :func:`to_target_frame`."""
    rot_back = np.swapaxes(rotation(heading_rad), -1, -2)
    shape = (xy_m.shape[0],) + (1,) * (xy_m.ndim - 2) + (2,)
    return _rotate(rot_back, xy_m) + origin_xy_m.reshape(shape)
