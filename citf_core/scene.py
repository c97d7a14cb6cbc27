"""The scene-centric tensor contract: one scene's V vehicles, encoded once each, and B targets.

Shapes: V vehicles (of one scene or several concatenated), H history steps, K neighbours
per vehicle, B targets, F future steps.

Positions are in a *scene frame*: the world translated so that the origin lies among the
vehicles (float32 keeps centimetres there), not rotated. Each vehicle's own frame (origin
at its current position, x along ``vehicle_heading_rad``) is derived inside the model; a
target's own frame is the target-centric frame of :class:`citf_core.batch.Batch`, so
predictions and training targets read exactly as there.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

from citf_core.batch import N_BEHAVIOUR, N_KINEMATICS, N_SAFETY, check_shapes, tensors_moved

# The fields a scene-centric model reads, in the order of its ``forward``.
SCENE_INPUT_FIELDS = (
    "kinematics",
    "safety",
    "behaviour",
    "history_mask",
    "vehicle_heading_rad",
    "neighbors",
    "targets",
)


@dataclass(frozen=True)
class SceneBatch:
    """Model inputs (and, for training and evaluation, targets) of B targets in scenes.

    kinematics: (V, H, 6) float32 x_m, y_m, vx_mps, vy_mps, ax_mps2, ay_mps2, scene frame.
    safety: (V, H, 5), behaviour: (V, H, 18) float32, raw spec units.
    history_mask: (V, H) bool, True where the step was observed (or interpolated).
    vehicle_heading_rad: (V,) float32, heading of each vehicle's own frame.
    neighbors: (V, K) int64, rows of each vehicle's K nearest vehicles of its own scene
        (-1 padded): the GCN's graph and, for targets, the interaction's agents.
    targets: (B,) int64 rows of the targets (fully observed histories).
    origin_xy_m: (B, 2), heading_rad: (B,): world pose of each target's frame.
    future_xy_m (B, F, 2), future_mask (B, F), lateral (B,), longitudinal (B,): training
        targets as in :class:`citf_core.batch.Batch`, or None.
    """

    kinematics: torch.Tensor
    safety: torch.Tensor
    behaviour: torch.Tensor
    history_mask: torch.Tensor
    vehicle_heading_rad: torch.Tensor
    neighbors: torch.Tensor
    targets: torch.Tensor
    origin_xy_m: torch.Tensor
    heading_rad: torch.Tensor
    future_xy_m: torch.Tensor | None = None
    future_mask: torch.Tensor | None = None
    lateral: torch.Tensor | None = None
    longitudinal: torch.Tensor | None = None

    def __post_init__(self) -> None:
        if self.kinematics.dim() != 3 or self.kinematics.shape[-1] != N_KINEMATICS:
            raise ValueError(f"kinematics must be (V, H, 6), got {tuple(self.kinematics.shape)}")
        v, h, _ = self.kinematics.shape
        b = int(self.targets.shape[0]) if self.targets.dim() == 1 else -1
        expected = {
            "safety": (v, h, N_SAFETY),
            "behaviour": (v, h, N_BEHAVIOUR),
            "history_mask": (v, h),
            "vehicle_heading_rad": (v,),
            "targets": (b,),
            "origin_xy_m": (b, 2),
            "heading_rad": (b,),
        }
        check_shapes(self, expected)
        if self.neighbors.dim() != 2 or self.neighbors.shape[0] != v:
            raise ValueError(f"neighbors must be (V, K), got {tuple(self.neighbors.shape)}")

    @property
    def size(self) -> int:
        """B, the number of targets."""
        return int(self.targets.shape[0])

    @property
    def vehicles(self) -> int:
        """V, the number of vehicles encoded."""
        return int(self.kinematics.shape[0])

    def to(self, device: torch.device | str) -> SceneBatch:
        """The same batch with every tensor moved to ``device``."""
        return SceneBatch(**tensors_moved(self, device))


def concat_scenes(scenes: list[SceneBatch]) -> SceneBatch:
    """One SceneBatch of several, block-diagonal: rows of each part shifted by the vehicles
    before it (neighbour padding stays -1); training targets kept only if all parts have
    them."""
    if len(scenes) == 1:
        return scenes[0]
    offsets, total = [], 0
    for s in scenes:
        offsets.append(total)
        total += s.vehicles
    neighbors = [
        torch.where(s.neighbors >= 0, s.neighbors + o, s.neighbors)
        for s, o in zip(scenes, offsets, strict=True)
    ]
    values = {
        f.name: torch.cat([getattr(s, f.name) for s in scenes])
        for f in fields(SceneBatch)
        if f.name not in ("neighbors", "targets")
        and all(getattr(s, f.name) is not None for s in scenes)
    }
    targets = torch.cat([s.targets + o for s, o in zip(scenes, offsets, strict=True)])
    return SceneBatch(**values, neighbors=torch.cat(neighbors), targets=targets)
