"""The app factory: ``create_app(settings)``; the model loads and warms up in the lifespan."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import numpy as np
import torch
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException
from starlette.middleware.gzip import GZipMiddleware

from citf_core.batch import N_BEHAVIOUR, N_KINEMATICS, N_SAFETY, Batch
from citf_core.features.kernels import compile_kernels
from citf_core.model import ExportedModel, load_exported
from citf_core.runtime import limit_blas_threads
from citf_core.sampling import SamplerConfig
from citf_core.scene import SceneBatch
from service.api import live, routes, stream
from service.api.auth import on_refusal
from service.api.errors import error_body, on_http_error, on_input_error, on_validation_error
from service.api.middleware import AdmissionGate, BodyLimit, ReplicaHeader, RequestMetrics
from service.inference import InferenceWorker, QueueFullError
from service.inference.admission import Admission, OverloadedError, TimedExecutor
from service.metrics import ServiceMetrics
from service.path_json import compile_renderer
from service.predictor import ModelIdentity, Predictor
from service.session import InputError, SessionConfig
from service.session.store import SessionStore
from service.settings import ServiceSettings
from service.tenants import (
    Defaults,
    KeyRing,
    RateLimiter,
    RateLimitError,
    UnauthorizedError,
    log,
)

GZIP_MIN_BYTES = 1024  # answers from this size on are gzipped for clients that accept it
# zlib level 1: most of level 9's saving on path JSON at a tenth of its CPU (bench/render.py);
# httpx and requests ask for gzip by default, so every such client pays it per answer
GZIP_LEVEL = 1


def create_app(settings: ServiceSettings, model: ExportedModel | None = None) -> FastAPI:
    """A FastAPI app serving ``settings.model_path`` (or an already loaded ``model``).

    The model is loaded (ValueError on a missing, corrupt or mismatched one), the worker
    started and the model warmed up when the app starts (lifespan), not at import. The
    keys are read here (ValueError on a key file that is missing or does not parse).
    """
    metrics = ServiceMetrics()
    keys = key_ring(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        limit_blas_threads(1)
        compile_kernels()  # the feature loops: seconds on a cold cache, not on a request
        compile_renderer()  # the path-to-JSON loop, likewise
        torch.set_num_threads(settings.torch_threads)
        loaded = (model or load_service_model(settings)).split_rows(settings.inference_parts)
        steps = TimedExecutor("citf-steps")
        predictor = build_predictor(settings, loaded, metrics, steps)
        predictor.store.owner_limit = keys.max_sessions
        app.state.predictor, app.state.store = predictor, predictor.store
        app.state.admission = Admission(
            predictor.worker, steps, settings.deadline_ms / 1e3, settings.retry_after_s
        )
        predictor.worker.start()
        if keys.open:
            log.warning(OPEN_MODE_WARNING, settings.host, settings.port)
        if settings.warmup:
            await warm_up(predictor)
        try:
            yield
        finally:
            predictor.worker.stop()

    app = FastAPI(
        title="CITF trajectory prediction",
        version="1",
        lifespan=lifespan,
        description="Online multimodal trajectory prediction; see docs/service.md.",
    )
    app.state.settings, app.state.metrics = settings, metrics
    app.state.keys, app.state.limiter = keys, RateLimiter(settings.key_burst_s)
    app.include_router(routes.router)
    app.include_router(stream.router)
    app.include_router(live.router)
    app.add_exception_handler(RequestValidationError, on_validation_error)
    app.add_exception_handler(HTTPException, on_http_error)
    app.add_exception_handler(InputError, on_input_error)
    app.add_exception_handler(QueueFullError, _on_queue_full)
    for refusal in (UnauthorizedError, RateLimitError, OverloadedError):
        app.add_exception_handler(refusal, on_refusal)
    # Inside the metrics, so that the latency includes compressing; smaller answers (an
    # error, a pending list) are not worth it.
    app.add_middleware(GZipMiddleware, minimum_size=GZIP_MIN_BYTES, compresslevel=GZIP_LEVEL)
    app.add_middleware(AdmissionGate)  # inside the metrics: refusals are counted
    app.add_middleware(RequestMetrics, metrics=metrics)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    if settings.replica_name:
        app.add_middleware(ReplicaHeader, name=settings.replica_name)
    return app


OPEN_MODE_WARNING = (
    "citf: OPEN MODE: no API keys are configured (CITF_API_KEYS_FILE, CITF_API_KEYS); "
    "anyone who reaches %s:%d can read, advance and delete every session"
)


def load_service_model(settings: ServiceSettings) -> ExportedModel:
    """The model of ``settings.model_path`` in the settings' runtime (ValueError as
    :func:`load_exported`); in ONNX Runtime on ``torch_threads`` intra-op threads per
    session (``split_rows`` then makes ``inference_parts`` sessions)."""
    return load_exported(
        settings.model_path, runtime=settings.runtime, threads=settings.torch_threads
    )


def key_ring(settings: ServiceSettings) -> KeyRing:
    """The configured keys (none: the open mode) with the settings' default limits."""
    defaults = Defaults(settings.key_max_sessions, settings.key_rate_per_s)
    return KeyRing(list(settings.api_keys), settings.api_keys_file, defaults)


def build_predictor(
    settings: ServiceSettings,
    model: ExportedModel,
    metrics: ServiceMetrics,
    steps: TimedExecutor | None = None,
) -> Predictor:
    """Sessions, store and worker configured from the settings and the model's manifest;
    ``steps`` runs the session steps and renderings (timed for admission)."""
    m = model.manifest
    config = SessionConfig(  # the model's own training windows (or scenes)
        model.sampler,
        model.features,
        settings.max_gap_s,
        settings.max_vehicles,
        model.scene,
        model.min_history_steps,
    )
    store = SessionStore(
        settings.max_sessions,
        settings.session_ttl_s,
        settings.session_evict_idle_s,
    )
    worker = InferenceWorker(
        model,
        max_batch=settings.max_batch,
        max_wait_s=settings.max_wait_ms / 1e3,
        queue_size=settings.queue_size,
        torch_threads=settings.torch_threads,
        observe=metrics.observe_batch,
    )
    identity = model_identity(model)
    metrics.model_info.info(
        {"name": identity.name, "version": identity.version, "kind": str(m["model_kind"])}
    )
    return Predictor(
        model, identity, config, store, worker, metrics, settings.max_history_points, steps
    )


def model_identity(model: ExportedModel) -> ModelIdentity:
    """The directory name and the model's version (a hash of its file and manifest)."""
    return ModelIdentity(model.path.resolve().name, model.version)


async def warm_up(predictor: Predictor, passes: int = 4) -> None:
    """A few forward passes of batches of the served shape, split and unsplit (the first
    calls compile, allocate, and let TorchScript's profiling executor specialise)."""
    sampler = predictor.config.sampler
    for b in (1, 16) * passes:
        if predictor.config.scene:
            await predictor.worker.submit(_still_scene(b, sampler.history_steps, sampler))
        else:
            await predictor.worker.submit(_still_windows(b, sampler))


def _still_windows(b: int, sampler: SamplerConfig) -> Batch:
    """B targets alone in their windows, standing at the origin."""
    h, n = sampler.history_steps, sampler.max_neighbors + 1
    return Batch(
        kinematics=torch.zeros(b, n, h, N_KINEMATICS),
        safety=torch.zeros(b, n, h, N_SAFETY),
        behaviour=torch.zeros(b, n, h, N_BEHAVIOUR),
        agent_mask=torch.from_numpy(np.eye(1, n, dtype=bool).repeat(b, 0)),
        history_mask=torch.ones(b, n, h, dtype=torch.bool),
        origin_xy_m=torch.zeros(b, 2),
        heading_rad=torch.zeros(b),
    )


def _still_scene(v: int, h: int, sampler: SamplerConfig) -> SceneBatch:
    """A scene of V vehicles 10 m apart in a row, every one a target."""
    kinematics = torch.zeros(v, h, N_KINEMATICS)
    kinematics[:, :, 0] = 10.0 * torch.arange(v, dtype=torch.float32)[:, None]
    rows = torch.arange(v)
    neighbors = torch.full((v, sampler.max_neighbors), -1, dtype=torch.long)
    for j in range(1, min(sampler.max_neighbors, v - 1) + 1):
        neighbors[:, j - 1] = (rows + j) % v  # the next vehicles down the row
    return SceneBatch(
        kinematics=kinematics,
        safety=torch.zeros(v, h, N_SAFETY),
        behaviour=torch.zeros(v, h, N_BEHAVIOUR),
        history_mask=torch.ones(v, h, dtype=torch.bool),
        vehicle_heading_rad=torch.zeros(v),
        neighbors=neighbors,
        targets=rows,
        origin_xy_m=torch.zeros(v, 2),
        heading_rad=torch.zeros(v),
    )


async def _on_queue_full(request: Request, exc: Exception) -> JSONResponse:
    request.app.state.metrics.errors.labels(kind="overloaded").inc()
    body = error_body("overloaded", "body", "inference queue is full; retry after a moment")
    retry = str(request.app.state.settings.retry_after_s)
    return JSONResponse(body, status_code=503, headers={"Retry-After": retry})
