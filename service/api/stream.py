"""``WS /v1/stream?session_id=...``: snapshots in, responses out, errors on the socket.

A bad message gets ``{"error": {...}, "status": N}`` (the HTTP status it would have had)
and the connection stays open; the session lives in the store, so it survives a
reconnect.
"""

from __future__ import annotations

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from service.api.errors import error_body, validation_body
from service.api.json import dumps
from service.api.schemas import PredictRequest, SessionId
from service.inference import QueueFullError
from service.predictor import Predictor
from service.session import InputError, TooLargeError

router = APIRouter()


@router.websocket("/v1/stream")
async def stream(websocket: WebSocket, session_id: SessionId = Query(...)) -> None:  # noqa: B008
    await websocket.accept()
    predictor: Predictor = websocket.app.state.predictor
    limit = websocket.app.state.settings.max_body_bytes
    try:
        while True:
            text = await websocket.receive_text()
            await websocket.send_text(await _answer(predictor, session_id, text, limit))
    except WebSocketDisconnect:
        return


async def _answer(predictor: Predictor, session_id: str, text: str, limit: int) -> str:
    metrics = predictor.metrics
    metrics.requests.labels(route="/v1/stream").inc()
    try:
        if len(text.encode()) > limit:
            raise TooLargeError("body", f"message larger than {limit} bytes")
        request = PredictRequest.model_validate_json(text)
        return dumps(await predictor.predict(request, session_id))
    except ValidationError as exc:
        body, status = validation_body(exc), 422
    except InputError as exc:
        body, status = error_body(exc.kind, exc.field, exc.message), exc.status
    except QueueFullError:
        body, status = error_body("overloaded", "body", "inference queue is full; retry"), 503
    metrics.errors.labels(kind=body["error"]["kind"]).inc()
    return dumps({**body, "status": status})
