"""One session's channel to the service: POST /v1/predict, or one WebSocket per session.

Both return an :class:`Answer` and never raise for a failed request: a refused
connection, a closed socket or a timeout is an answer with ``status=None``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from dataclasses import dataclass
from typing import Any, Protocol

import httpx
import websockets
from websockets.asyncio.client import ClientConnection, connect

SESSION_HEADER = "X-Session-Id"  # what the load balancer hashes (docs/deploy.md)
REPLICA_HEADER = "X-Replica"


@dataclass(frozen=True)
class Answer:
    """What one snapshot got back; ``status`` None is a transport failure."""

    status: int | None
    body: dict[str, Any] | None
    latency_s: float
    replica: str | None = None
    error: str = ""


class Transport(Protocol):
    async def send(self, body: dict[str, Any]) -> Answer: ...

    async def close(self) -> None: ...


class HttpTransport:
    """POST /v1/predict with the session id in the body and in ``X-Session-Id``."""

    def __init__(self, client: httpx.AsyncClient, session_id: str) -> None:
        self.client = client
        self.headers = {SESSION_HEADER: session_id}

    async def send(self, body: dict[str, Any]) -> Answer:
        started = time.perf_counter()
        try:
            r = await self.client.post("/v1/predict", json=body, headers=self.headers)
        except httpx.TransportError as exc:
            return Answer(None, None, time.perf_counter() - started, error=type(exc).__name__)
        latency = time.perf_counter() - started
        payload = _json_or_none(r.content)
        return Answer(r.status_code, payload, latency, r.headers.get(REPLICA_HEADER))

    async def close(self) -> None:
        return None


class WsTransport:
    """``WS /v1/stream?session_id=ID``; reconnects on the next snapshot after a failure."""

    def __init__(self, ws_url: str, session_id: str, timeout_s: float) -> None:
        self.url = f"{ws_url.rstrip('/')}/v1/stream?session_id={session_id}"
        self.headers = {SESSION_HEADER: session_id}
        self.timeout_s = timeout_s
        self.ws: ClientConnection | None = None
        self.replica: str | None = None

    async def send(self, body: dict[str, Any]) -> Answer:
        started = time.perf_counter()
        try:
            if self.ws is None:
                self.ws = await connect(
                    self.url, additional_headers=self.headers, open_timeout=self.timeout_s,
                    max_size=None, compression=None,
                )  # fmt: skip
                if self.ws.response is not None:
                    self.replica = self.ws.response.headers.get(REPLICA_HEADER)
            await self.ws.send(json.dumps(body))
            text = await _recv(self.ws, self.timeout_s)
        except websockets.InvalidStatus as exc:
            status = exc.response.status_code
            return Answer(status, None, time.perf_counter() - started, error="handshake")
        except (OSError, TimeoutError, websockets.WebSocketException) as exc:
            await self.close()
            return Answer(None, None, time.perf_counter() - started, error=type(exc).__name__)
        latency = time.perf_counter() - started
        payload = _json_or_none(text.encode() if isinstance(text, str) else text)
        status = 200
        if payload is not None and "error" in payload:
            status = int(payload.get("status", 500))
        return Answer(status, payload, latency, self.replica)

    async def close(self) -> None:
        ws, self.ws = self.ws, None
        if ws is not None:
            with contextlib.suppress(OSError, websockets.WebSocketException):
                await ws.close()


async def _recv(ws: ClientConnection, timeout_s: float) -> str | bytes:
    return await asyncio.wait_for(ws.recv(), timeout_s)


def _json_or_none(content: bytes) -> dict[str, Any] | None:
    try:
        value = json.loads(content)
    except ValueError:
        return None  # e.g. nginx's HTML 502 page
    return value if isinstance(value, dict) else None
