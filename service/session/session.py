"""One AV stream's state: per-vehicle tracks on the model grid and the scene's features.

A snapshot at time t advances every grid tick k with k * dt in (last tick, t]: each
vehicle's last observation and the new one are resampled onto the grid by the sampler's
one resampler, and :class:`IncrementalFeatures` is stepped once per tick with the
vehicles present then. Nothing is mutated until the whole snapshot has been accepted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from citf_core.features import FeatureConfig, IncrementalFeatures
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.grid import EDGE_TOL
from service.session.errors import InputError, StaleTimestampError
from service.session.observation import Observation, Snapshot, VehicleId, id_order_key
from service.session.plan import TrackPlan, plan_observation
from service.session.track import VehicleTrack
from service.session.validate import validate_derived, validate_snapshot

if TYPE_CHECKING:
    from service.inference import InferenceResult
    from service.session.inputs import TargetInputs

# (generation, tick, wanted target ids): equal keys mean equal model inputs
ReuseKey = tuple[int, int | None, tuple[VehicleId, ...]]


@dataclass(frozen=True)
class Reusable:
    """A session's last forward pass with the targets, flags and frames it was made for
    (``inputs`` without the model input arrays), and the key they were made for."""

    key: ReuseKey
    inputs: TargetInputs
    result: InferenceResult | None


@dataclass(frozen=True)
class SessionStep:
    """One accepted snapshot's effect on a session, made by :meth:`Session.plan`.

    plans: one per vehicle of the snapshot; features: the feature state after its ticks
    (the session's own when it steps none); rows: (id, k) -> (23,) feature rows; stale:
    tracks to drop; restarted: ids whose existing track starts over.
    """

    t_s: float
    plans: list[TrackPlan]
    features: IncrementalFeatures
    rows: dict[tuple[VehicleId, int], np.ndarray]
    stale: list[VehicleId]
    restarted: list[VehicleId]
    tick: int  # the session's latest grid index once committed

    @property
    def changes_grid(self) -> bool:
        """Whether grid data may change (a tick written, a track dropped or restarted):
        then the session's generation moves and no earlier forward pass can be reused."""
        return bool(self.stale) or any(len(p.ticks) or p.restart for p in self.plans)


@dataclass(frozen=True)
class SessionState:
    """What :meth:`Session.commit` replaces (:meth:`Session.saved`)."""

    tracks: dict[VehicleId, VehicleTrack]
    features: IncrementalFeatures
    last_t_s: float | None
    tick: int | None
    snapshots: int
    generation: int
    reusable: Reusable | None


@dataclass(frozen=True)
class SessionConfig:
    """Sampler and feature configuration (from the model's manifest) and gap policy.

    max_gap_s: a vehicle unseen for longer restarts its track; shorter gaps are filled
    by interpolation. Tracks unseen for max(max_gap_s, history) are dropped.
    """

    sampler: SamplerConfig
    features: FeatureConfig
    max_gap_s: float = 1.0
    max_vehicles: int = 200
    scene: bool = False  # the model reads a scene (build_scene), not windows (build_samples)
    # the least history (steps) a target needs, None: the full one (the model's manifest)
    min_history_steps: int | None = None

    @property
    def target_history_steps(self) -> int:
        """The history (grid steps, current included) a vehicle needs to be a target."""
        return self.min_history_steps or self.sampler.history_steps

    @property
    def drop_after_s(self) -> float:
        return max(self.max_gap_s, self.sampler.history_s + self.sampler.dt_s)


class Session:
    """Tracks and feature state of one stream; see the module docstring."""

    def __init__(self, config: SessionConfig) -> None:
        self.config = config
        self.tracks: dict[VehicleId, VehicleTrack] = {}
        self.features = IncrementalFeatures(config.features, config.sampler.dt_s)
        self.last_t_s: float | None = None
        self.tick: int | None = None  # latest grid index at or before last_t_s
        self.snapshots = 0
        # Bumped whenever grid data may change (a tick written, a track dropped or restarted):
        # equal generations at one tick mean equal model inputs, so a prediction can be reused.
        self.generation = 0
        self.reusable: Reusable | None = None  # see service.session.tick

    def apply(self, snapshot: Snapshot) -> list[VehicleId]:
        """Advance the session to the snapshot; returns the ids whose track restarted.

        Raises InputError (StaleTimestampError for a timestamp not after the last one)
        and leaves the session unchanged.
        """
        return self.commit(self.plan(snapshot))

    def plan(self, snapshot: Snapshot) -> SessionStep:
        """What the snapshot would do, computed without changing the session (InputError,
        StaleTimestampError as :meth:`apply`); :meth:`commit` carries it out."""
        validate_snapshot(snapshot, self.config.max_vehicles)
        t = snapshot.timestamp_s
        if self.last_t_s is not None and t <= self.last_t_s:
            raise StaleTimestampError(
                "timestamp", f"{t!r} is not after the session's last timestamp {self.last_t_s!r}"
            )
        plans = [self._plan(obs, t) for obs in snapshot.vehicles]
        validate_derived(snapshot, [p.values_now for p in plans])
        features, rows = self._step_features(plans)
        seen = {p.vehicle_id for p in plans}
        stale = [
            vid
            for vid, tr in self.tracks.items()
            if vid not in seen
            and tr.last_t_s is not None
            and t - tr.last_t_s > self.config.drop_after_s
        ]
        restarted = [p.vehicle_id for p in plans if p.restart and p.vehicle_id in self.tracks]
        if stale:
            features = features.copy() if features is self.features else features
            features.forget(stale)
        now = math.floor(t / self.config.sampler.dt_s + EDGE_TOL)
        tick = now if self.tick is None else max(self.tick, now)
        return SessionStep(t, plans, features, rows, stale, restarted, tick)

    def reuse_key(self, wanted: Sequence[VehicleId], step: SessionStep | None = None) -> ReuseKey:
        """The key of the model inputs for ``wanted`` now, or once ``step`` is committed."""
        if step is None:
            return (self.generation, self.tick, tuple(wanted))
        return (self.generation + int(step.changes_grid), step.tick, tuple(wanted))

    def commit(self, step: SessionStep) -> list[VehicleId]:
        """Carry out a step :meth:`plan` made on this session as it still is; returns the
        ids whose track restarted."""
        self._commit(step)
        return step.restarted

    def saved(self) -> SessionState:
        """The session as it is, to go back to with :meth:`restore`: committing a step
        replaces these objects and changes none of them, so keeping them is enough."""
        return SessionState(
            dict(self.tracks),
            self.features,
            self.last_t_s,
            self.tick,
            self.snapshots,
            self.generation,
            self.reusable,
        )

    def restore(self, state: SessionState) -> None:
        """Go back to a :meth:`saved` state (a snapshot accepted, then refused after all)."""
        self.tracks = dict(state.tracks)
        self.features = state.features
        self.last_t_s, self.tick = state.last_t_s, state.tick
        self.snapshots, self.generation = state.snapshots, state.generation
        self.reusable = state.reusable

    def _plan(self, obs: Observation, t_s: float) -> TrackPlan:
        sampler = self.config.sampler
        return plan_observation(
            obs,
            t_s,
            self.tracks.get(obs.vehicle_id),
            scene_tick=self.tick,
            history_steps=sampler.history_steps,
            dt_s=sampler.dt_s,
            max_gap_s=self.config.max_gap_s,
        )

    def _step_features(
        self, plans: list[TrackPlan]
    ) -> tuple[IncrementalFeatures, dict[tuple[VehicleId, int], np.ndarray]]:
        """Step a copy of the feature state over the new ticks; (copy, (id, k) -> (23,)).

        A snapshot that steps no tick and restarts no track (between two ticks) changes
        nothing: the state itself is returned, uncopied."""
        by_tick: dict[int, list[tuple[VehicleId, np.ndarray]]] = {}
        for p in plans:
            for k, values in zip(p.ticks.tolist(), p.values, strict=True):
                if self.tick is None or k > self.tick:
                    by_tick.setdefault(k, []).append((p.vehicle_id, values))
        restarted = [p.vehicle_id for p in plans if p.restart]
        if not by_tick and not restarted:
            return self.features, {}
        features = self.features.copy()
        features.forget(restarted)
        rows: dict[tuple[VehicleId, int], np.ndarray] = {}
        for k in sorted(by_tick):
            members = sorted(by_tick[k], key=lambda m: id_order_key(m[0]))
            ids = [m[0] for m in members]
            kin = np.stack([m[1] for m in members])
            try:
                out = features.step(k, ids, kin[:, 0:2], kin[:, 2:4], kin[:, 4:6])
            except ValueError as exc:
                when = f"at grid time {k * self.config.sampler.dt_s:.3f} s"
                raise InputError("vehicles", f"{when}: {exc}") from exc
            rows.update({(vid, k): row for vid, row in zip(ids, out, strict=True)})
        return features, rows

    def _commit(self, step: SessionStep) -> None:
        t_s = step.t_s
        for p in step.plans:
            _write_track(p, step.rows, self.tick)
            p.track.commit_observation(
                t_s, p.values_now, p.heading_raw, p.heading_correction, p.velocity_known
            )
            self.tracks[p.vehicle_id] = p.track
        self.features = step.features
        self.last_t_s = t_s
        self.tick = step.tick
        self.snapshots += 1
        for vid in step.stale:
            del self.tracks[vid]
        if step.changes_grid:
            self.generation += 1  # conservative: a restart or a new vehicle counts too


def _write_track(
    plan: TrackPlan, rows: dict[tuple[VehicleId, int], np.ndarray], scene_tick: int | None
) -> None:
    """Write the plan's grid steps; steps the scene had already passed (a gap being
    refilled) get features interpolated between the last row before and the first after."""
    track, vid = plan.track, plan.vehicle_id
    new = [k for k in plan.ticks.tolist() if scene_tick is None or k > scene_tick]
    k_a = track.last_tick
    f_a = track.features_at(k_a).copy() if k_a is not None and track.has(k_a) else None
    k_b = new[0] if new else None
    for k, values in zip(plan.ticks.tolist(), plan.values, strict=True):
        if (vid, k) in rows:
            track.write(k, _heading_wrapped(values), rows[(vid, k)], interpolated=False)
            continue
        if f_a is None or k_a is None:
            continue  # cannot happen: a passed tick implies an earlier step of this track
        if k_b is None:
            feats = f_a
        else:
            w = (k - k_a) / (k_b - k_a)
            feats = f_a + w * (rows[(vid, k_b)] - f_a)
        track.write(k, _heading_wrapped(values), feats, interpolated=True)


def _heading_wrapped(values: np.ndarray) -> np.ndarray:
    """(7,) values with the unwrapped heading wrapped back to (-pi, pi] as offline."""
    out = values.copy()
    out[6] = np.angle(np.exp(1j * values[6]))
    return out
