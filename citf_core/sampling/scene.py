"""The scene sampler: one scene's recent history -> scene-centric model inputs.

The twin of :func:`citf_core.sampling.window.build_samples` for the scene-centric model:
the same neighbours (:func:`nearest_neighbors`) and the same target frames
(:func:`target_heading`), but every vehicle appears once. Used as is by the sample maker
and the service.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

from citf_core.batch import N_SAFETY
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.frame import filled_history_xy, target_heading
from citf_core.sampling.window import SceneHistory, check_targets_observed, nearest_neighbors
from citf_core.scene import SceneBatch


@dataclass(frozen=True)
class SceneArrays:
    """Numpy twin of :class:`citf_core.scene.SceneBatch`'s inputs (same fields, shapes
    and frames); ``scene_origin_xy_m`` (2,) is the world position of the scene frame."""

    kinematics: np.ndarray
    safety: np.ndarray
    behaviour: np.ndarray
    history_mask: np.ndarray
    vehicle_heading_rad: np.ndarray
    neighbors: np.ndarray
    targets: np.ndarray
    origin_xy_m: np.ndarray
    heading_rad: np.ndarray
    scene_origin_xy_m: np.ndarray

    @property
    def size(self) -> int:
        """B, the number of targets."""
        return int(self.targets.size)

    def to_batch(self, **targets: Any) -> SceneBatch:
        """A torch SceneBatch (float32 / bool / int64), with optional training targets."""

        def conv(a: np.ndarray) -> torch.Tensor:
            if a.dtype == bool or a.dtype == np.int64:
                return torch.from_numpy(a)
            return torch.from_numpy(a.astype(np.float32))

        names = [f.name for f in fields(self) if f.name != "scene_origin_xy_m"]
        return SceneBatch(**{n: conv(getattr(self, n)) for n in names}, **targets)


def vehicle_headings(scene: SceneHistory, config: SamplerConfig) -> np.ndarray:
    """(V,) the frame heading of every vehicle, by :func:`target_heading`; a vehicle seen
    for part of the history counts its displacement from its first observed step."""
    filled = filled_history_xy(scene.kinematics[:, :, :2], scene.mask)
    return target_heading(
        filled, scene.kinematics[:, -1, 2:4], scene.heading_rad, config.heading_min_speed_mps
    )


def build_scene(
    scene: SceneHistory, targets: np.ndarray, config: SamplerConfig, partial: bool = False
) -> SceneArrays:
    """Scene-centric inputs of the given targets (B,) (scene rows). Every target must be
    observed over the whole history unless ``partial`` (as for :func:`build_samples`)."""
    targets = np.asarray(targets, dtype=np.int64)
    check_targets_observed(scene, targets, partial)
    kin = scene.kinematics
    mask = scene.mask
    center = kin[:, -1, :2].mean(axis=0)  # float64: the scene frame keeps float32 precise
    local = kin.copy()
    local[..., :2] -= center
    heading = vehicle_headings(scene, config)
    rows = np.arange(kin.shape[0])
    feats = np.where(mask[..., None], scene.features, 0.0)
    return SceneArrays(
        kinematics=np.where(mask[..., None], local, 0.0),
        safety=feats[..., :N_SAFETY],
        behaviour=feats[..., N_SAFETY:],
        history_mask=mask.copy(),
        vehicle_heading_rad=heading,
        neighbors=nearest_neighbors(kin[:, -1, :2], rows, heading, config).astype(np.int64),
        targets=targets,
        origin_xy_m=kin[targets, -1, :2],
        heading_rad=heading[targets],
        scene_origin_xy_m=center,
    )
