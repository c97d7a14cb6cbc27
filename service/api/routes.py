"""HTTP routes: thin handlers over the Predictor, the session store and the metrics."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service.api.auth import TenantDep
from service.api.autoware import AutowarePredictRequest, AutowarePredictResponse
from service.api.convert import snapshot_request
from service.api.deps import (
    AdmissionDep,
    KeysDep,
    MetricsDep,
    PredictorDep,
    SessionHeaderDep,
    StoreDep,
    check_session_header,
    request_targets,
)
from service.api.json import json_response
from service.api.schemas import (
    ErrorResponse,
    PredictRequest,
    PredictResponse,
    SessionId,
    SessionInfo,
)
from service.autoware import autoware_answer, autoware_error, keep_tables, to_predict_request
from service.session import InputError
from service.session.observation import id_order_key
from service.tenants import KeyRing

router = APIRouter()
_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse} for code in (400, 401, 404, 409, 413, 422, 429, 503)
}
SessionPath = Annotated[SessionId, Path()]
# OpenAPI links: an answer's session_id addresses the session routes (stateful clients and
# schemathesis' state machine follow them).
_SESSION_LINKS = {
    name: {
        "operationId": op,
        "parameters": {
            "path.session_id": "$response.body#/session_id",
            "header.x-session-id": "$response.body#/session_id",  # the routing key agrees
        },
    }
    for name, op in (("GetSession", "get_session"), ("DeleteSession", "delete_session"))
}
_PREDICT_RESPONSES: dict[int | str, dict[str, Any]] = {
    **_ERRORS,
    200: {"description": "The prediction", "links": _SESSION_LINKS},
}


@router.post(
    "/v1/predict",
    response_model=PredictResponse,
    responses=_PREDICT_RESPONSES,
    operation_id="predict",
)
async def predict(
    body: PredictRequest,
    predictor: PredictorDep,
    header: SessionHeaderDep,
    tenant: TenantDep,
    admission: AdmissionDep,
) -> Response:
    """Advance the tenant's ``session_id`` (or a stateless throwaway session) and predict;
    refused (503) before any work when the expected wait is over the deadline."""
    check_session_header(header, body.session_id, "the body's session_id")
    with admission.admit(request_targets(body)):
        answer = await predictor.predict(snapshot_request(body), body.session_id, tenant.name)
        return json_response(answer)


@router.post("/v1/predict/autoware", response_model=AutowarePredictResponse, responses=_ERRORS)
async def predict_autoware(
    body: AutowarePredictRequest,
    predictor: PredictorDep,
    header: SessionHeaderDep,
    tenant: TenantDep,
    admission: AdmissionDep,
) -> Response:
    """The same prediction with Autoware's TrackedObjects in and PredictedObjects out
    (docs/autoware.md); errors name the Autoware request's fields."""
    check_session_header(header, body.session_id, "the body's session_id")
    request = to_predict_request(body)
    with admission.admit(request_targets(request)):
        try:
            answer = await predictor.predict(
                snapshot_request(request), body.session_id, tenant.name, render=keep_tables
            )
        except InputError as exc:
            raise autoware_error(exc) from exc
    return json_response(autoware_answer(body, answer))


@router.get(
    "/v1/sessions/{session_id}",
    response_model=SessionInfo,
    responses=_ERRORS,
    operation_id="get_session",
)
def get_session(
    session_id: SessionPath, store: StoreDep, header: SessionHeaderDep, tenant: TenantDep
) -> SessionInfo:
    """Vehicles tracked and the last timestamp of one of the tenant's sessions (404 for
    another tenant's)."""
    check_session_header(header, session_id, "the path's session_id")
    with store.lock:  # a thread-pool thread: read the session as one state
        session = store.get(session_id, tenant.name)
        ids = sorted(session.tracks, key=id_order_key)
        last_t_s, snapshots = session.last_t_s, session.snapshots
    return SessionInfo(
        session_id=session_id,
        vehicles=len(ids),
        vehicle_ids=ids,
        last_timestamp=last_t_s,
        snapshots=snapshots,
    )


@router.delete(
    "/v1/sessions/{session_id}", status_code=204, responses=_ERRORS, operation_id="delete_session"
)
def delete_session(
    session_id: SessionPath, store: StoreDep, header: SessionHeaderDep, tenant: TenantDep
) -> Response:
    check_session_header(header, session_id, "the path's session_id")
    store.delete(session_id, tenant.name)
    return Response(status_code=204)


@router.get("/v1/model")
def model_manifest(predictor: PredictorDep, tenant: TenantDep, keys: KeysDep) -> dict[str, Any]:
    """The exported model's manifest, without the training run's local paths, with the
    name and version the service reports, what runs it, and its authentication mode."""
    ident = predictor.identity
    manifest = public_manifest(predictor.model.manifest)
    return {
        "name": ident.name,
        "version": ident.version,
        "runtime": predictor.model.runtime,
        "auth": auth_mode(keys),
        "manifest": manifest,
    }


def auth_mode(keys: KeyRing) -> str:
    """``open`` (no key configured: anyone may use every session) or ``keys``."""
    return "open" if keys.open else "keys"


# Keys of the training summary that hold local paths (data, checkpoints, run directories)
_PATH_KEYS = frozenset({"data", "val_data", "init", "out", "out_dir", "run_dir", "checkpoint"})


def public_manifest(manifest: dict[str, Any]) -> dict[str, Any]:
    """The manifest without local file system paths: the training summary's path keys and
    any of its strings that look like a path are dropped (they tell a caller where the
    training data and checkpoints live on the machine that trained the model)."""
    out = dict(manifest)
    summary = out.get("training_summary")
    if isinstance(summary, dict):
        out["training_summary"] = _without_paths(summary)
    return out


def _without_paths(value: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, item in value.items():
        if key in _PATH_KEYS or _is_path(item):
            continue
        out[key] = _without_paths(item) if isinstance(item, dict) else item
    return out


def _is_path(value: object) -> bool:
    if isinstance(value, str):
        return "/" in value or "\\" in value or value.startswith("~")
    if isinstance(value, list) and value:
        return all(_is_path(v) for v in value)
    return False


@router.get("/healthz")
def healthz(keys: KeysDep) -> dict[str, str]:
    """The process is up (no key needed); ``auth`` says whether it runs open."""
    return {"status": "ok", "auth": auth_mode(keys)}


@router.get("/readyz", responses={503: {"model": ErrorResponse}})
def readyz(predictor: PredictorDep) -> JSONResponse:
    """Ready when the model is loaded and its worker runs."""
    if not predictor.worker.alive:
        return JSONResponse({"status": "not ready"}, status_code=503)
    return JSONResponse({"status": "ready"})


@router.get("/metrics")
def metrics(
    m: MetricsDep, store: StoreDep, predictor: PredictorDep, admission: AdmissionDep
) -> Response:
    """Prometheus text format (no key needed; tenants appear by their configured name)."""
    with store.lock:  # a thread-pool thread: one consistent count
        store.expire()
        m.active_sessions.set(len(store))
        m.tracked_vehicles.set(store.tracked_vehicles())
        owners = store.owners()
    m.tenant_sessions.clear()  # a tenant without sessions has no series
    for owner, n in owners.items():
        m.tenant_sessions.labels(tenant=owner).set(n)
    m.queue_depth.set(predictor.worker.depth)
    m.expected_wait.set(admission.expected_wait_s())
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)
