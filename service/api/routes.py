"""HTTP routes: thin handlers over the Predictor, the session store and the metrics."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service.api.deps import MetricsDep, PredictorDep, StoreDep
from service.api.json import json_response
from service.api.schemas import ErrorResponse, PredictRequest, PredictResponse, SessionInfo
from service.session.observation import id_order_key

router = APIRouter()
_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse} for code in (404, 409, 413, 422, 429, 503)
}


@router.post("/v1/predict", response_model=PredictResponse, responses=_ERRORS)
async def predict(body: PredictRequest, predictor: PredictorDep) -> Response:
    """Advance ``session_id`` (or a stateless throwaway session) and predict."""
    return json_response(await predictor.predict(body, body.session_id))


@router.get("/v1/sessions/{session_id}", response_model=SessionInfo, responses=_ERRORS)
def get_session(session_id: str, store: StoreDep) -> SessionInfo:
    """Vehicles tracked and the last timestamp of a session."""
    session = store.get(session_id)
    ids = sorted(session.tracks, key=id_order_key)
    return SessionInfo(
        session_id=session_id,
        vehicles=len(ids),
        vehicle_ids=ids,
        last_timestamp=session.last_t_s,
        snapshots=session.snapshots,
    )


@router.delete("/v1/sessions/{session_id}", status_code=204, responses=_ERRORS)
def delete_session(session_id: str, store: StoreDep) -> Response:
    store.delete(session_id)
    return Response(status_code=204)


@router.get("/v1/model")
def model_manifest(predictor: PredictorDep) -> dict[str, Any]:
    """The exported model's manifest, with the name and version the service reports."""
    ident = predictor.identity
    return {"name": ident.name, "version": ident.version, "manifest": predictor.model.manifest}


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
    store.expire()
    m.active_sessions.set(len(store))
    m.tracked_vehicles.set(store.tracked_vehicles())
    m.queue_depth.set(predictor.worker.depth)
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)
