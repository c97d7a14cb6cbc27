"""HTTP routes: thin handlers over the Predictor, the session store and the metrics."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service.api.deps import (
    MetricsDep,
    PredictorDep,
    SessionHeaderDep,
    StoreDep,
    check_session_header,
)
from service.api.json import json_response
from service.api.schemas import (
    ErrorResponse,
    PredictRequest,
    PredictResponse,
    SessionId,
    SessionInfo,
)
from service.session.observation import id_order_key

router = APIRouter()
_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse} for code in (400, 404, 409, 413, 422, 429, 503)
}
SessionPath = Annotated[SessionId, Path()]


@router.post("/v1/predict", response_model=PredictResponse, responses=_ERRORS)
async def predict(
    body: PredictRequest, predictor: PredictorDep, header: SessionHeaderDep
) -> Response:
    """Advance ``session_id`` (or a stateless throwaway session) and predict."""
    check_session_header(header, body.session_id, "the body's session_id")
    return json_response(await predictor.predict(body, body.session_id))


@router.get("/v1/sessions/{session_id}", response_model=SessionInfo, responses=_ERRORS)
def get_session(session_id: SessionPath, store: StoreDep, header: SessionHeaderDep) -> SessionInfo:
    """Vehicles tracked and the last timestamp of a session."""
    check_session_header(header, session_id, "the path's session_id")
    with store.lock:  # a thread-pool thread: read the session as one state
        session = store.get(session_id)
        ids = sorted(session.tracks, key=id_order_key)
        last_t_s, snapshots = session.last_t_s, session.snapshots
    return SessionInfo(
        session_id=session_id,
        vehicles=len(ids),
        vehicle_ids=ids,
        last_timestamp=last_t_s,
        snapshots=snapshots,
    )


@router.delete("/v1/sessions/{session_id}", status_code=204, responses=_ERRORS)
def delete_session(session_id: SessionPath, store: StoreDep, header: SessionHeaderDep) -> Response:
    check_session_header(header, session_id, "the path's session_id")
    store.delete(session_id)
    return Response(status_code=204)


@router.get("/v1/model")
def model_manifest(predictor: PredictorDep) -> dict[str, Any]:
    """The exported model's manifest, without the training run's local paths, with the
    name and version the service reports."""
    ident = predictor.identity
    manifest = public_manifest(predictor.model.manifest)
    return {"name": ident.name, "version": ident.version, "manifest": manifest}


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
def healthz() -> dict[str, str]:
    """The process is up."""
    return {"status": "ok"}


@router.get("/readyz", responses={503: {"model": ErrorResponse}})
def readyz(predictor: PredictorDep) -> JSONResponse:
    """Ready when the model is loaded and its worker runs."""
    if not predictor.worker.alive:
        return JSONResponse({"status": "not ready"}, status_code=503)
    return JSONResponse({"status": "ready"})


@router.get("/metrics")
def metrics(m: MetricsDep, store: StoreDep, predictor: PredictorDep) -> Response:
    """Prometheus text format."""
    with store.lock:  # a thread-pool thread: one consistent count
        store.expire()
        m.active_sessions.set(len(store))
        m.tracked_vehicles.set(store.tracked_vehicles())
    m.queue_depth.set(predictor.worker.depth)
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)
