"""Snapshot in, predicted objects out: sessions, features, the worker, world-frame paths.

No web imports: the HTTP routes and the WebSocket convert their requests to a
SnapshotRequest and call :meth:`Predictor.predict`.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from citf_core.model import ExportedModel
from service.inference import InferenceResult, InferenceWorker, QueueFullError
from service.kinematic import PathRenderer, kinematic_objects, kinematic_targets
from service.live import LiveFeed
from service.metrics import ServiceMetrics
from service.path_json import render_paths
from service.responses import build_objects
from service.session import (
    InputError,
    Session,
    SessionConfig,
    Snapshot,
    SnapshotRequest,
    TargetInputs,
    VehicleId,
    target_inputs,
)
from service.session.inputs import tick_offset_s, wanted_targets
from service.session.replay import check_histories, history_snapshots
from service.session.session import Reusable, ReuseKey, SessionState, SessionStep
from service.session.store import OPEN_OWNER, SessionStore


@dataclass(frozen=True)
class ModelIdentity:
    """Name (the model directory) and version (content hash) reported with predictions."""

    name: str
    version: str


@dataclass(frozen=True)
class _Step:
    """A request's session step: the session after it, the ids whose track restarted, the
    kept session as it was before (None for a new one), the reuse key, the last forward
    pass to reuse (None: run the model) and the targets' inputs."""

    session: Session
    restarted: set[object]
    before: SessionState | None
    key: ReuseKey | None
    hit: Reusable | None
    inputs: TargetInputs


class SessionLocks:
    """One asyncio.Lock per session id while requests of it are in flight (event loop
    only), so that one session's snapshots are applied in the order they arrive."""

    def __init__(self) -> None:
        self._locks: dict[str, tuple[asyncio.Lock, int]] = {}

    @contextlib.asynccontextmanager
    async def hold(self, session_id: str) -> AsyncIterator[None]:
        lock, users = self._locks.get(session_id, (asyncio.Lock(), 0))
        self._locks[session_id] = (lock, users + 1)
        try:
            async with lock:
                yield
        finally:
            lock, users = self._locks[session_id]
            if users == 1:
                del self._locks[session_id]
            else:
                self._locks[session_id] = (lock, users - 1)

    def __len__(self) -> int:
        return len(self._locks)


class Predictor:
    """Turns one request into one response dict (the PredictResponse schema)."""

    def __init__(
        self,
        model: ExportedModel,
        identity: ModelIdentity,
        config: SessionConfig,
        store: SessionStore,
        worker: InferenceWorker,
        metrics: ServiceMetrics,
        max_history_points: int,
        steps: ThreadPoolExecutor | None = None,
    ) -> None:
        self.model = model
        self.identity = identity
        self.config = config
        self.store = store
        self.worker = worker
        self.metrics = metrics
        self.max_history_points = max_history_points
        self._locks = SessionLocks()
        self.live = LiveFeed()  # answers of the sessions a live view watches
        # one thread: session steps of different sessions would only contend for the GIL
        # (``steps``: one the caller times, for admission)
        self._steps = steps or ThreadPoolExecutor(max_workers=1, thread_name_prefix="citf-steps")

    async def predict(
        self,
        request: SnapshotRequest,
        session_id: str | None,
        owner: str = OPEN_OWNER,
        *,
        render: PathRenderer = render_paths,
    ) -> dict[str, Any]:
        """Advance the owner's session (or a throwaway one) and predict the ready targets.

        The feature work and the rendering run in one worker thread, so a large request
        never stalls the event loop (health checks, other requests' I/O); requests of one
        session run one after the other."""
        modes = len(self.model.mode_names)
        if request.max_paths is not None and request.max_paths > modes:
            raise InputError("max_paths", f"the model predicts {modes} paths per object")
        if session_id is None:
            return await self._predict(request, None, owner, render)
        async with self._locks.hold(session_id):
            answer = await self._predict(request, session_id, owner, render)
            self.live.publish(owner, session_id, request, answer)  # in order, in the lock
            return answer

    async def _predict(
        self,
        request: SnapshotRequest,
        session_id: str | None,
        owner: str,
        render: PathRenderer,
    ) -> dict[str, Any]:
        started = time.perf_counter()
        loop = asyncio.get_running_loop()
        step = await loop.run_in_executor(self._steps, self._step, request, session_id, owner)
        inputs, session = step.inputs, step.session
        features_s = time.perf_counter() - started
        if step.hit is not None:
            result = self._reused(step.hit)
        else:
            try:
                result = await self._infer(inputs, session, step.key)
            except InputError:
                self._take_back(session_id, session, step.before, owner)
                raise
        self.metrics.feature_seconds.observe(features_s)
        objects, pending = await loop.run_in_executor(
            self._steps, self._objects, request, step, result, render
        )
        self.metrics.predictions.inc(inputs.size)
        self.metrics.kinematic.inc(len(objects) - inputs.size)
        queue_s = result.queue_s if result else 0.0
        self.metrics.queue_seconds.observe(queue_s)
        return {
            "header": {"stamp": request.snapshot.timestamp_s, "frame_id": request.frame_id},
            "model": {"name": self.identity.name, "version": self.identity.version},
            "session_id": session_id,
            "objects": objects,
            "pending": pending,
            "timing": {
                "features_ms": 1e3 * features_s,
                "queue_ms": 1e3 * queue_s,
                "inference_ms": 1e3 * result.inference_s if result else 0.0,
                "total_ms": 1e3 * (time.perf_counter() - started),
            },
        }

    def _step(self, request: SnapshotRequest, session_id: str | None, owner: str) -> _Step:
        """The session advanced by the request's snapshot and the model inputs of its
        targets (or the last forward pass to reuse); in a worker thread, holding the
        store's lock while the session changes (the session routes read it)."""
        snapshot = request.snapshot
        wanted = wanted_targets(snapshot, request.targets)  # before anything is mutated
        with self.store.lock:
            session, restarted, before = self._advance(request, snapshot, session_id, wanted, owner)
            key = session.reuse_key(wanted) if session_id is not None else None
            hit = session.reusable if key is not None else None
            if hit is not None and hit.key == key:
                inputs = replace(hit.inputs, offset_s=tick_offset_s(session, snapshot))
                return _Step(session, restarted, before, key, hit, inputs)
            inputs = target_inputs(session, snapshot, wanted)
        return _Step(session, restarted, before, key, None, inputs)

    def _objects(
        self,
        request: SnapshotRequest,
        step: _Step,
        result: InferenceResult | None,
        render: PathRenderer,
    ) -> tuple[list[dict[str, Any]], list[VehicleId]]:
        """The answer's objects (the model's, then the kinematic ones) and the targets left
        without any: with ``kinematic_fallback`` the model's pending targets get a
        kinematic path when their velocity is known (read from the session's tracks,
        which no other request changes while this session's lock is held)."""
        inputs = step.inputs
        objects = build_objects(
            inputs, result, step.restarted, self.model.mode_names, self.config,
            request.max_paths, render,
        )  # fmt: skip
        if not request.kinematic_fallback or not inputs.pending:
            return objects, inputs.pending
        kin = kinematic_targets(step.session, inputs.pending)
        sampler = self.config.sampler
        extra = kinematic_objects(kin, step.restarted, sampler.dt_s, sampler.future_steps, render)
        return objects + extra, kin.pending

    def _reused(self, hit: Reusable) -> InferenceResult | None:
        """A snapshot between two 5 Hz ticks, for the same targets: the session's grid data,
        hence the model's inputs and outputs, are those of its last forward pass, and only
        the paths' shift to the snapshot's time (``offset_s``) differs, which comes after
        this. None when no target was ready then (nor is now)."""
        if hit.result is None:
            return None
        self.metrics.reused.inc(len(hit.inputs.ids))
        return replace(hit.result, queue_s=0.0, inference_s=0.0, batch_size=0)

    def _advance(
        self,
        request: SnapshotRequest,
        snapshot: Snapshot,
        session_id: str | None,
        wanted: list[VehicleId],
        owner: str,
    ) -> tuple[Session, set[object], SessionState | None]:
        """The session after the snapshot, the ids whose track restarted, and the kept
        session as it was before (None for a new one). A full inference queue is refused
        (503) before anything changes, so that the retry can succeed, unless the answer
        needs no new forward pass (a kept session between two ticks, for the same
        targets)."""
        existing = self.store.find(session_id, owner) if session_id is not None else None
        if existing is not None:
            times = request.history_times()
            check_histories(snapshot.timestamp_s, times, self.max_history_points)
            step = existing.plan(snapshot)
            if self.worker.full and _needs_pass(existing, step, wanted):
                raise QueueFullError("inference queue is full")
            before = existing.saved()
            restarted = existing.commit(step)
            self.store.touch(session_id or "", owner)
            return existing, set(restarted), before
        if self.worker.full:
            raise QueueFullError("inference queue is full")
        session = self._from_history(request, snapshot)
        restarted = session.apply(snapshot)
        if session_id is not None:
            self.store.put(session_id, session, owner)
        return session, set(restarted), None

    def _take_back(
        self, session_id: str | None, session: Session, before: SessionState | None, owner: str
    ) -> None:
        """Undo a snapshot whose forward pass was refused after all (422): a kept session
        goes back to ``before`` unless a later snapshot was committed on top of this one
        during the pass (then there is nothing clean to go back to); a new one leaves the
        store."""
        if session_id is None:
            return
        if before is None:
            if self.store.find(session_id, owner) is session:
                self.store.delete(session_id, owner)
        elif session.snapshots == before.snapshots + 1:
            session.restore(before)

    def _from_history(self, request: SnapshotRequest, snapshot: Snapshot) -> Session:
        """A fresh session with the vehicles' histories replayed into it."""
        session = Session(self.config)
        histories = request.history_points()
        for past in history_snapshots(snapshot, histories, self.max_history_points):
            try:
                session.apply(past)
            except InputError as exc:
                raise InputError(
                    "vehicles.history", f"at t = {past.timestamp_s!r} s: {exc}"
                ) from exc
        return session

    async def _infer(
        self, inputs: TargetInputs, session: Session, key: ReuseKey | None
    ) -> InferenceResult | None:
        """The model's rows for the targets; remembered on the session under ``key`` unless
        a later snapshot moved the session on during the pass."""
        result = None
        if inputs.inputs is not None:
            result = await self.worker.submit(inputs.inputs.to_batch())
            if not all(_within_bounds(a) for a in result.arrays.values()):
                raise InputError("vehicles", "these inputs are outside what the model can predict")
        if key is not None and key == session.reuse_key(key[2]):
            session.reusable = Reusable(key, inputs.frames_only(), result)
        return result


def _needs_pass(session: Session, step: SessionStep, wanted: list[VehicleId]) -> bool:
    """Whether answering after ``step`` takes a forward pass (not a reuse of the last):
    the same key :meth:`predict` looks up once the step is committed."""
    last = session.reusable
    return last is None or last.key != session.reuse_key(wanted, step)


# Model outputs beyond this (metres in the target frame, or unitless) are not predictions;
# with world coordinates bounded at 1e7 m by the schema it also keeps every path number
# inside what service.path_json can write.
_MAX_OUTPUT = 1e9


def _within_bounds(values: np.ndarray) -> bool:
    return bool((np.abs(values) < _MAX_OUTPUT).all())  # False for NaN and inf too
