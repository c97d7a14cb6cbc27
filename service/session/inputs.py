"""A session's model inputs at its latest grid tick, for the requested targets."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from citf_core.sampling.scene import SceneArrays, build_scene
from citf_core.sampling.window import SampleArrays, SceneHistory, build_samples
from service.session.observation import Snapshot, VehicleId, id_order_key
from service.session.session import Session
from service.session.track import windows
from service.session.validate import validate_targets


@dataclass(frozen=True)
class TargetInputs:
    """B targets ready for the model, and the vehicles that are not ready yet.

    ids: the B target ids, the targets of ``inputs`` (windows, or one scene) in order.
    interpolated: (B,) bool, some step of the target's history was filled across a gap.
    tick: the grid index the inputs describe (None before the first tick).
    offset_s: snapshot time minus the tick's time, >= 0.
    origin_xy_m (B, 2), heading_rad (B,): each target frame's world pose (the paths'
    way back to the world), kept when the arrays themselves are dropped (``frames_only``).
    """

    ids: list[VehicleId]
    inputs: SampleArrays | SceneArrays | None
    interpolated: np.ndarray
    pending: list[VehicleId]
    tick: int | None
    offset_s: float
    origin_xy_m: np.ndarray
    heading_rad: np.ndarray

    @property
    def size(self) -> int:
        return len(self.ids)

    def frames_only(self) -> TargetInputs:
        """The same without the model input arrays (~1 MB for 30 targets): what a session
        keeps to answer again from its last forward pass."""
        return replace(self, inputs=None)


def _none_ready(pending: list[VehicleId], k: int | None, offset_s: float) -> TargetInputs:
    empty = np.zeros(0, bool)
    return TargetInputs([], None, empty, pending, k, offset_s, np.zeros((0, 2)), np.zeros(0))


def wanted_targets(snapshot: Snapshot, requested: Sequence[VehicleId] | None) -> list[VehicleId]:
    """The requested target ids (validated), default every vehicle of the snapshot."""
    if requested is not None:
        return validate_targets(requested, snapshot)
    return [o.vehicle_id for o in snapshot.vehicles]


def tick_offset_s(session: Session, snapshot: Snapshot) -> float:
    """Snapshot time minus the time of the session's latest tick (0 before the first)."""
    k = session.tick
    return 0.0 if k is None else max(0.0, snapshot.timestamp_s - k * session.config.sampler.dt_s)


def target_inputs(
    session: Session, snapshot: Snapshot, wanted: Sequence[VehicleId] | None
) -> TargetInputs:
    """Inputs of the wanted targets (ids from :func:`wanted_targets`; None: every vehicle
    of the snapshot) observed for the history the model needs at the session's tick (the
    full one, or ``target_history_steps`` for a model trained on young tracks too); the
    others are pending."""
    wanted = list(wanted) if wanted is not None else wanted_targets(snapshot, None)
    k = session.tick
    offset = tick_offset_s(session, snapshot)
    scene, interp = _scene(session, k)
    if scene is None or k is None:
        return _none_ready(wanted, k, offset)
    row_of = {vid: i for i, vid in enumerate(scene.ids.tolist())}
    needed = session.config.target_history_steps
    partial = needed < session.config.sampler.history_steps
    full = np.asarray(scene.mask.sum(axis=1) >= needed)  # tracks have no gaps
    ready = [vid for vid in wanted if vid in row_of and full[row_of[vid]]]
    ready_set = set(ready)
    pending = [vid for vid in wanted if vid not in ready_set]
    if not ready:
        return _none_ready(pending, k, offset)
    rows = np.array([row_of[vid] for vid in ready], dtype=np.int64)
    build = build_scene if session.config.scene else build_samples
    x = build(scene, rows, session.config.sampler, partial=partial)
    return TargetInputs(ready, x, interp[rows], pending, k, offset, x.origin_xy_m, x.heading_rad)


def _scene(session: Session, k: int | None) -> tuple[SceneHistory | None, np.ndarray]:
    """The SceneHistory of the vehicles present at tick k (id order) and (V,) gap flags."""
    if k is None:
        return None, np.zeros(0, bool)
    present = sorted((vid for vid, tr in session.tracks.items() if tr.has(k)), key=id_order_key)
    if not present:
        return None, np.zeros(0, bool)
    values, features, mask, interp = windows([session.tracks[vid] for vid in present], k)
    ids = np.empty(len(present), dtype=object)
    ids[:] = present
    scene = SceneHistory(
        ids=ids,
        kinematics=values[:, :, :6],
        features=features,
        mask=mask,
        heading_rad=values[:, -1, 6],
    )
    return scene, np.asarray(interp.any(axis=1))
