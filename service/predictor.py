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
from functools import partial
from typing import Any

import numpy as np

from citf_core.model import ExportedModel
from service.inference import InferenceResult, InferenceWorker, QueueFullError
from service.kinematic import PathRenderer, kinematic_objects, kinematic_targets
from service.live import LiveFeed
from service.metrics import ServiceMetrics
from service.path_json import render_paths
from service.responses import build_objects
from service.session import InputError, SessionConfig, SnapshotRequest, VehicleId
from service.session.session import Reusable
from service.session.store import OPEN_OWNER, SessionStore
from service.session.tick import SessionStepper, Tick


@dataclass(frozen=True)
class ModelIdentity:
    """Name (the model directory) and version (content hash) reported with predictions."""

    name: str
    version: str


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
        self.sessions = SessionStepper(store, config, max_history_points)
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

        The session step and the rendering run in one worker thread, so a large request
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
        """Step the session, run the model (or reuse its last pass), render the answer."""
        started = time.perf_counter()
        loop = asyncio.get_running_loop()
        step = partial(self.sessions.step, request, session_id, owner, before_pass=self._room)
        tick = await loop.run_in_executor(self._steps, step)
        features_s = time.perf_counter() - started
        if tick.hit is not None:
            result = self._reused(tick.hit)
        else:
            try:
                result = await self._infer(tick)
            except InputError:
                self.sessions.take_back(tick)
                raise
        self.metrics.feature_seconds.observe(features_s)
        objects, pending = await loop.run_in_executor(
            self._steps, self._objects, request, tick, result, render
        )
        self.metrics.predictions.inc(tick.inputs.size)
        self.metrics.kinematic.inc(len(objects) - tick.inputs.size)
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

    def _room(self) -> None:
        """Refuse (503) a step whose answer needs a forward pass while the queue is full."""
        if self.worker.full:
            raise QueueFullError("inference queue is full")

    def _objects(
        self,
        request: SnapshotRequest,
        tick: Tick,
        result: InferenceResult | None,
        render: PathRenderer,
    ) -> tuple[list[dict[str, Any]], list[VehicleId]]:
        """The answer's objects (the model's, then the kinematic ones) and the targets left
        without any: with ``kinematic_fallback`` the model's pending targets get a
        kinematic path when their velocity is known (read from the session's tracks,
        which no other request changes while this session's lock is held)."""
        inputs = tick.inputs
        objects = build_objects(
            inputs, result, tick.restarted, self.model.mode_names, self.config,
            request.max_paths, render,
        )  # fmt: skip
        if not request.kinematic_fallback or not inputs.pending:
            return objects, inputs.pending
        kin = kinematic_targets(tick.session, inputs.pending)
        sampler = self.config.sampler
        extra = kinematic_objects(kin, tick.restarted, sampler.dt_s, sampler.future_steps, render)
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

    async def _infer(self, tick: Tick) -> InferenceResult | None:
        """The model's rows for the tick's targets, remembered on its session for reuse."""
        result = None
        inputs = tick.inputs.inputs
        if inputs is not None:
            result = await self.worker.submit(inputs.to_batch())
            if not all(_within_bounds(a) for a in result.arrays.values()):
                raise InputError("vehicles", "these inputs are outside what the model can predict")
        self.sessions.remember(tick, result)
        return result


# Model outputs beyond this (metres in the target frame, or unitless) are not predictions;
# with world coordinates bounded at 1e7 m by the schema it also keeps every path number
# inside what service.path_json can write.
_MAX_OUTPUT = 1e9


def _within_bounds(values: np.ndarray) -> bool:
    return bool((np.abs(values) < _MAX_OUTPUT).all())  # False for NaN and inf too
