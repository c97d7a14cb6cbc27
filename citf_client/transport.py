"""One session's channel to the service: POST /v1/predict, or one WebSocket per session.

Every transport returns an :class:`Answer` and never raises for a failed request: a
refused connection, a closed socket or a timeout is an answer with ``status=None``, so
the resume rule (:mod:`citf_client.resume`) sees every failure the same way. The sync
forms mirror the async ones over ``httpx.Client`` and ``websockets.sync``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol
from urllib.parse import quote

import httpx
import orjson
import websockets
import websockets.sync.client as ws_sync
from websockets.asyncio.client import ClientConnection, connect

SESSION_HEADER = "X-Session-Id"  # what the load balancer hashes (docs/deploy.md)
REPLICA_HEADER = "X-Replica"
PREDICT_PATH = "/v1/predict"
STREAM_PATH = "/v1/stream"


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


class SyncTransport(Protocol):
    def send(self, body: dict[str, Any]) -> Answer: ...

    def close(self) -> None: ...


def stream_url(base_url: str, session_id: str) -> str:
    """``ws(s)://HOST/v1/stream?session_id=ID`` for an ``http(s)://`` base URL."""
    ws_base = "ws" + base_url.rstrip("/").removeprefix("http")
    return f"{ws_base}{STREAM_PATH}?session_id={quote(session_id, safe='')}"


class HttpTransport:
    """POST /v1/predict with the session id in the body and in ``X-Session-Id``."""

    def __init__(self, client: httpx.AsyncClient, session_id: str) -> None:
        self.client = client
        self.headers = {SESSION_HEADER: session_id}

    async def send(self, body: dict[str, Any]) -> Answer:
        started = time.perf_counter()
        try:
            r = await self.client.post(PREDICT_PATH, json=body, headers=self.headers)
        except httpx.TransportError as exc:
            return Answer(None, None, time.perf_counter() - started, error=type(exc).__name__)
        return http_answer(r, time.perf_counter() - started)

    async def close(self) -> None:
        return None


class SyncHttpTransport:
    """The sync form of :class:`HttpTransport`."""

    def __init__(self, client: httpx.Client, session_id: str) -> None:
        self.client = client
        self.headers = {SESSION_HEADER: session_id}

    def send(self, body: dict[str, Any]) -> Answer:
        started = time.perf_counter()
        try:
            r = self.client.post(PREDICT_PATH, json=body, headers=self.headers)
        except httpx.TransportError as exc:
            return Answer(None, None, time.perf_counter() - started, error=type(exc).__name__)
        return http_answer(r, time.perf_counter() - started)

    def close(self) -> None:
        return None


class WsTransport:
    """``WS /v1/stream?session_id=ID``; reconnects on the next snapshot after a failure."""

    def __init__(
        self, url: str, session_id: str, timeout_s: float, headers: Mapping[str, str] | None = None
    ) -> None:
        self.url = url
        self.headers = {**(headers or {}), SESSION_HEADER: session_id}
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
            text = await asyncio.wait_for(self.ws.recv(), self.timeout_s)
        except websockets.InvalidStatus as exc:
            status = exc.response.status_code
            return Answer(status, None, time.perf_counter() - started, error="handshake")
        except (OSError, TimeoutError, websockets.WebSocketException) as exc:
            await self.close()
            return Answer(None, None, time.perf_counter() - started, error=type(exc).__name__)
        return ws_answer(text, time.perf_counter() - started, self.replica)

    async def close(self) -> None:
        ws, self.ws = self.ws, None
        if ws is not None:
            with contextlib.suppress(OSError, websockets.WebSocketException):
                await ws.close()


class SyncWsTransport:
    """The sync form of :class:`WsTransport` (``websockets.sync``)."""

    def __init__(
        self, url: str, session_id: str, timeout_s: float, headers: Mapping[str, str] | None = None
    ) -> None:
        self.url = url
        self.headers = {**(headers or {}), SESSION_HEADER: session_id}
        self.timeout_s = timeout_s
        self.ws: ws_sync.ClientConnection | None = None
        self.replica: str | None = None

    def send(self, body: dict[str, Any]) -> Answer:
        started = time.perf_counter()
        try:
            if self.ws is None:
                # Entered as a context (closed in close()): the form websockets asks for.
                self.ws = ws_sync.connect(
                    self.url, additional_headers=self.headers, open_timeout=self.timeout_s,
                    max_size=None, compression=None,
                ).__enter__()  # fmt: skip
                if self.ws.response is not None:
                    self.replica = self.ws.response.headers.get(REPLICA_HEADER)
            self.ws.send(json.dumps(body))
            text = self.ws.recv(timeout=self.timeout_s)
        except websockets.InvalidStatus as exc:
            status = exc.response.status_code
            return Answer(status, None, time.perf_counter() - started, error="handshake")
        except (OSError, TimeoutError, websockets.WebSocketException) as exc:
            self.close()
            return Answer(None, None, time.perf_counter() - started, error=type(exc).__name__)
        return ws_answer(text, time.perf_counter() - started, self.replica)

    def close(self) -> None:
        ws, self.ws = self.ws, None
        if ws is not None:
            with contextlib.suppress(OSError, websockets.WebSocketException):
                ws.close()


def http_answer(r: httpx.Response, latency_s: float) -> Answer:
    return Answer(r.status_code, json_or_none(r.content), latency_s, r.headers.get(REPLICA_HEADER))


def ws_answer(text: str | bytes, latency_s: float, replica: str | None) -> Answer:
    """A stream message as an Answer: an in-band ``{"error", "status"}`` keeps its status."""
    payload = json_or_none(text.encode() if isinstance(text, str) else text)
    status = 200
    if payload is not None and "error" in payload:
        status = int(payload.get("status", 500))
    return Answer(status, payload, latency_s, replica)


def json_or_none(content: bytes) -> dict[str, Any] | None:
    """The answer's JSON object, None if it is none. orjson: a 30-vehicle answer of every
    path is ~0.7 MB, and the standard library's parser was most of a replay's CPU."""
    try:
        value = orjson.loads(content)
    except ValueError:
        return None  # e.g. nginx's HTML 502 page
    return value if isinstance(value, dict) else None
