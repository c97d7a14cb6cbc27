"""The live view: ``GET /v1/sessions/{id}/view`` (the page) and ``GET /v1/sessions/{id}/live``
(its feed: Server-Sent Events of each new answer of that session).

The page holds no data and is the same for every session, so it is served without a key
(a browser's navigation cannot send one); the feed is the tenant's like the session
routes: ``Authorization: Bearer KEY`` (the page asks for the key and sends it with
``fetch``, so it never appears in a URL or a log), 404 for another tenant's session or an
unknown one. The feed only reads: it neither advances the session nor keeps it alive.
"""

from __future__ import annotations

import asyncio
import functools
from collections.abc import AsyncIterator
from importlib import resources
from typing import Any

from fastapi import APIRouter
from fastapi.responses import HTMLResponse, StreamingResponse

from service.api.auth import TenantDep
from service.api.deps import PredictorDep, SessionHeaderDep, StoreDep, check_session_header
from service.api.json import dumps
from service.api.routes import SessionPath
from service.api.schemas import ErrorResponse
from service.live import LiveFeed
from service.session import InputError
from service.session.store import SessionStore

router = APIRouter()

HEARTBEAT_S = 5.0  # a comment this often keeps proxies from closing an idle feed
MAX_WATCHERS = 8  # feeds open at once per session
# The page may load nothing and talk to nothing but this service; no framing (a key prompt)
PAGE_HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'unsafe-inline'; "
    "style-src 'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-cache",
}
FEED_HEADERS = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}  # nginx: no buffering


class WatchLimitError(InputError):
    """A session already watched by MAX_WATCHERS feeds (429)."""

    kind = "too_many_watchers"
    status = 429


@functools.cache
def page() -> str:
    """The view's HTML (package data of ``service``)."""
    return resources.files("service").joinpath("static/live.html").read_text(encoding="utf-8")


_BAD_ID: dict[int | str, dict[str, Any]] = {422: {"model": ErrorResponse}}


@router.get("/v1/sessions/{session_id}/view", response_class=HTMLResponse, responses=_BAD_ID)
def view(session_id: SessionPath) -> HTMLResponse:
    """The live view of a session: a page that draws each answer of its feed."""
    return HTMLResponse(page(), headers=PAGE_HEADERS)


# Not in the OpenAPI schema, like the WebSocket: an endless stream is no request and
# answer (docs/service.md describes it)
@router.get("/v1/sessions/{session_id}/live", include_in_schema=False)
def live(
    session_id: SessionPath,
    store: StoreDep,
    predictor: PredictorDep,
    header: SessionHeaderDep,
    tenant: TenantDep,
) -> StreamingResponse:
    """Server-Sent Events of one of the tenant's sessions: ``watching`` once, then an
    ``answer`` (its data: service.live.live_message) for each answer the session gives
    from then on, and ``end`` when the session has expired or been deleted."""
    check_session_header(header, session_id, "the path's session_id")
    store.get(session_id, tenant.name)  # 404 for an unknown session, another's included
    if predictor.live.watchers(tenant.name, session_id) >= MAX_WATCHERS:
        raise WatchLimitError("session_id", f"{MAX_WATCHERS} views already watch this session")
    events = _events(predictor.live, store, tenant.name, session_id)
    return StreamingResponse(events, media_type="text/event-stream", headers=FEED_HEADERS)


async def _events(
    feed: LiveFeed, store: SessionStore, owner: str, session_id: str
) -> AsyncIterator[bytes]:
    with feed.watch(owner, session_id) as watch:
        yield _event("watching", dumps({"session_id": session_id}).encode())
        while True:
            message = await watch.take(HEARTBEAT_S)
            if message is not None:
                yield _event("answer", message)
            elif await asyncio.to_thread(store.find, session_id, owner) is None:
                yield _event("end", dumps({"session_id": session_id}).encode())
                return
            else:
                yield b": keep-alive\n\n"


def _event(name: str, data: bytes) -> bytes:
    """One SSE event; ``data`` is JSON, which holds no raw newline."""
    return b"event: " + name.encode() + b"\ndata: " + data + b"\n\n"
