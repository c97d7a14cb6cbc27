"""The window sampler: one scene's recent history -> model inputs for chosen targets.

Used as is by the sample maker (offline, over recordings) and by the service (online,
over a session's buffer), so that the model is fed at run time exactly what it was
trained on.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

from citf_core.batch import N_BEHAVIOUR, N_KINEMATICS, N_SAFETY, Batch
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.frame import filled_history_xy, rotation, target_heading, to_target_frame


@dataclass(frozen=True)
class SceneHistory:
    """The last H grid steps of the V vehicles present at the current step.

    ids: (V,) vehicle ids. kinematics: (V, H, 6) world x, y, vx, vy, ax, ay on the grid,
    current step last. features: (V, H, 23) the spec features (FEATURE_NAMES order).
    mask: (V, H) bool, True where the step is observed (mask[:, -1] is all True).
    heading_rad: (V,) the source's heading at the current step, NaN where unknown.
    """

    ids: np.ndarray
    kinematics: np.ndarray
    features: np.ndarray
    mask: np.ndarray
    heading_rad: np.ndarray

    def __post_init__(self) -> None:
        v = self.ids.shape[0]
        h = self.kinematics.shape[1] if self.kinematics.ndim == 3 else -1
        expected = {
            "kinematics": (v, h, N_KINEMATICS),
            "features": (v, h, N_SAFETY + N_BEHAVIOUR),
            "mask": (v, h),
            "heading_rad": (v,),
        }
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {getattr(self, name).shape}")


@dataclass(frozen=True)
class SampleArrays:
    """Numpy twin of :class:`citf_core.batch.Batch` (same fields, shapes and frames)."""

    kinematics: np.ndarray
    safety: np.ndarray
    behaviour: np.ndarray
    agent_mask: np.ndarray
    history_mask: np.ndarray
    origin_xy_m: np.ndarray
    heading_rad: np.ndarray

    def to_batch(self, **targets: Any) -> Batch:
        """A torch Batch (float32 / bool), with optional training targets (tensors)."""

        def conv(a: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(a if a.dtype == bool else a.astype(np.float32))

        return Batch(**{f.name: conv(getattr(self, f.name)) for f in fields(self)}, **targets)


def nearest_neighbors(
    current_xy_m: np.ndarray, targets: np.ndarray, heading_rad: np.ndarray, config: SamplerConfig
) -> np.ndarray:
    """(B, K) scene rows of each target's K nearest vehicles within the radius, -1 padded.

    current_xy_m: (V, 2) positions now. targets: (B,) scene rows. heading_rad: (B,) the
    targets' frame headings: the part of a distance ahead of the target counts divided by
    ``config.neighbor_ahead_scale`` and the part across it counts times
    ``config.neighbor_lateral_scale``.
    """
    offset = current_xy_m[targets][:, None, :] - current_xy_m[None, :, :]  # (B, V, 2)
    cos, sin = np.cos(heading_rad)[:, None, None], np.sin(heading_rad)[:, None, None]
    if config.neighbor_ahead_scale != 1.0:
        forward = np.concatenate([cos, sin], -1)
        ahead_m = np.maximum(-(offset * forward).sum(-1), 0.0)  # (B, V)
        offset = offset + (1.0 - 1.0 / config.neighbor_ahead_scale) * ahead_m[..., None] * forward
    if config.neighbor_lateral_scale != 1.0:
        left = np.concatenate([-sin, cos], -1)
        across_m = (offset * left).sum(-1)  # (B, V)
        offset = offset + (config.neighbor_lateral_scale - 1.0) * across_m[..., None] * left
    d = np.linalg.norm(offset, axis=-1)
    d[np.arange(targets.size), targets] = np.inf
    d[d > config.neighbor_radius_m] = np.inf
    k = min(config.max_neighbors, current_xy_m.shape[0])
    order = np.argsort(d, axis=1, kind="stable")[:, :k]
    rows = np.where(np.isfinite(np.take_along_axis(d, order, axis=1)), order, -1)
    return np.pad(rows, ((0, 0), (0, config.max_neighbors - k)), constant_values=-1)


def check_targets_observed(scene: SceneHistory, targets: np.ndarray, partial: bool) -> None:
    """ValueError unless every target (B,) is observed over the whole history, or, with
    ``partial`` (the training windows of young tracks), at the current step."""
    if partial and not scene.mask[targets, -1].all():
        raise ValueError("every target must be observed at the current step")
    if not partial and not scene.mask[targets].all():
        raise ValueError("every target needs a fully observed history")


def build_samples(
    scene: SceneHistory, targets: np.ndarray, config: SamplerConfig, partial: bool = False
) -> SampleArrays:
    """Model inputs of the given targets (B,) (scene rows), each in its own frame.

    Agent slot 0 is the target, slots 1..K its nearest neighbours (mask-padded). Every
    target must be observed over the whole history unless ``partial``; a target seen for
    part of it gets its frame as a neighbour would (:func:`filled_history_xy`).
    """
    targets = np.asarray(targets, dtype=np.int64)
    check_targets_observed(scene, targets, partial)
    kin = scene.kinematics
    origin = kin[targets, -1, :2]
    heading = target_heading(
        filled_history_xy(kin[targets, :, :2], scene.mask[targets]),
        kin[targets, -1, 2:4],
        scene.heading_rad[targets],
        config.heading_min_speed_mps,
    )
    agents = np.concatenate(
        [targets[:, None], nearest_neighbors(kin[:, -1, :2], targets, heading, config)], 1
    )
    valid = agents >= 0
    rows = np.where(valid, agents, 0)
    rot = rotation(heading)
    hist_mask = scene.mask[rows] & valid[:, :, None]
    local = np.concatenate(
        [
            to_target_frame(kin[rows, :, 0:2], origin, rot, is_position=True),
            to_target_frame(kin[rows, :, 2:4], origin, rot, is_position=False),
            to_target_frame(kin[rows, :, 4:6], origin, rot, is_position=False),
        ],
        axis=-1,
    )
    feats = np.where(hist_mask[..., None], scene.features[rows], 0.0)
    return SampleArrays(
        kinematics=np.where(hist_mask[..., None], local, 0.0),
        safety=feats[..., :N_SAFETY],
        behaviour=feats[..., N_SAFETY:],
        agent_mask=valid,
        history_mask=hist_mask,
        origin_xy_m=origin,
        heading_rad=heading,
    )
