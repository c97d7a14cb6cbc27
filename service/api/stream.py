"""``WS /v1/stream?session_id=...``: snapshots in, responses out, errors on the socket.

A bad message gets ``{"error": {...}, "status": N}`` (the HTTP status it would have had)
and the connection stays open; the session lives in the store, so it survives a
reconnect. Text and binary frames both carry UTF-8 JSON. A ``session_id`` that POST would
refuse gets the same error in-band, then the socket is closed (1008: policy violation);
so does an ``X-Session-Id`` header that is not the query's ``session_id`` (400).
Before the socket is accepted, its ``Origin`` (when sent) must be allowed and its
``Authorization`` a known key (else an HTTP 403 / 401 / 429 and no socket); the session
is the key's tenant's, and every message spends one request of its rate and passes
admission like a POST (in-band 429 / 503).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect
from pydantic import TypeAdapter, ValidationError

from service.api.auth import websocket_tenant
from service.api.convert import snapshot_request
from service.api.deps import check_session_header, request_targets
from service.api.errors import error_body, validation_body
from service.api.json import dumps
from service.api.schemas import PredictRequest, SessionId
from service.inference import QueueFullError
from service.inference.admission import Admission
from service.predictor import Predictor
from service.session import InputError, TooLargeError
from service.tenants import Tenant

router = APIRouter()


_SESSION_ID: TypeAdapter[str] = TypeAdapter(SessionId)
POLICY_VIOLATION = 1008


@router.websocket("/v1/stream")
async def stream(websocket: WebSocket, session_id: str = Query(...)) -> None:
    tenant = await websocket_tenant(websocket)
    if tenant is None:
        return
    await websocket.accept()
    predictor: Predictor = websocket.app.state.predictor
    try:
        _SESSION_ID.validate_python(session_id)
    except ValidationError as exc:  # the query is not validated for WebSockets by FastAPI
        body = error_body("invalid_input", "session_id", str(exc.errors()[0]["msg"]))
        await websocket.send_text(_refusal(predictor, body, 422))
        await websocket.close(POLICY_VIOLATION, "invalid session_id")
        return
    try:
        header = websocket.headers.get("x-session-id")
        check_session_header(header, session_id, "the query's session_id")
    except InputError as exc:  # the load balancer would route by the header
        body = error_body(exc.kind, exc.field, exc.message)
        await websocket.send_text(_refusal(predictor, body, exc.status))
        await websocket.close(POLICY_VIOLATION, "X-Session-Id is not session_id")
        return
    limit = websocket.app.state.settings.max_body_bytes
    try:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("text")
            if data is None:
                data = message.get("bytes") or b""
            answer = await _answer(websocket, tenant, session_id, data, limit)
            await websocket.send_text(answer)
    except WebSocketDisconnect:
        return


async def _answer(
    websocket: WebSocket, tenant: Tenant, session_id: str, data: str | bytes, limit: int
) -> str:
    """The answer to one text or binary message (UTF-8 JSON)."""
    state = websocket.app.state
    predictor: Predictor = state.predictor
    state.metrics.requests.labels(route="/v1/stream").inc()
    status = 200
    try:
        state.limiter.take(tenant)
        size = len(data) if isinstance(data, bytes) else len(data.encode())
        if size > limit:
            raise TooLargeError("body", f"message larger than {limit} bytes")
        request = PredictRequest.model_validate_json(data)
        if request.session_id not in (None, session_id):
            raise InputError(
                "session_id",
                f"{request.session_id!r} is not this stream's session_id {session_id!r}",
            )
        admission: Admission = state.admission
        with admission.admit(request_targets(request)):
            answer = await predictor.predict(snapshot_request(request), session_id, tenant.name)
            return dumps(answer)
    except ValidationError as exc:
        body, status = validation_body(exc), 422
    except InputError as exc:
        body, status = error_body(exc.kind, exc.field, exc.message), exc.status
    except QueueFullError:
        body, status = error_body("overloaded", "body", "inference queue is full; retry"), 503
    finally:
        state.metrics.tenant_requests.labels(tenant=tenant.name, status=str(status)).inc()
    return _refusal(predictor, body, status)


def _refusal(predictor: Predictor, body: dict[str, Any], status: int) -> str:
    predictor.metrics.errors.labels(kind=body["error"]["kind"]).inc()
    return dumps({**body, "status": status})
