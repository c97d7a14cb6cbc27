"""``CitfClient`` (sync, ``httpx.Client``) and ``AsyncCitfClient`` (``httpx.AsyncClient``).

Both hold one connection pool to one service URL; ``predict`` is the stateless (or
one-shot) call, ``session`` a sequence of snapshots over HTTP or the WebSocket stream
with the resume logic of :mod:`citf_client.session`. ``api_key`` is sent as
``Authorization: Bearer KEY`` on every request and stream handshake. Answers come
uncompressed unless ``compress``: gzip costs the server more than the rendering of the
answer, worth it on a slow link only (docs/performance.md, Rendering and answer size).
"""

from __future__ import annotations

import math
import time
import uuid
from collections.abc import Sequence
from typing import Any, Literal

import httpx

from citf_client.errors import CitfError
from citf_client.models import Prediction, SessionInfo, VehicleLike, vehicle_dicts
from citf_client.session import AsyncSession, Session, typed
from citf_client.transport import (
    PREDICT_PATH,
    SESSION_HEADER,
    HttpTransport,
    SyncHttpTransport,
    SyncWsTransport,
    WsTransport,
    http_answer,
    stream_url,
)

TransportName = Literal["http", "ws"]
DEFAULT_LIMITS = httpx.Limits(max_connections=100, max_keepalive_connections=20)  # httpx's


def check_url(url: str) -> str:
    """``url`` if it is an http(s) URL with a valid port, else ValueError saying why."""
    if not url.startswith(("http://", "https://")):
        raise ValueError(f"url must start with http:// or https://, not {url!r}")
    try:
        port = httpx.URL(url).port
    except httpx.InvalidURL as exc:
        raise ValueError(f"url {url!r} is not a valid URL: {exc}") from exc
    if port is not None and not 0 < port < 65536:
        raise ValueError(f"url {url!r}: port {port} is not in 1-65535")
    return url


def _headers(api_key: str | None, compress: bool = False) -> dict[str, str]:
    """The headers of every request: the key, and whether answers may be gzipped."""
    headers = {"Accept-Encoding": "gzip" if compress else "identity"}
    return headers | ({"Authorization": f"Bearer {api_key}"} if api_key else {})


def _predict_body(
    timestamp: float, vehicles: Sequence[VehicleLike], session_id: str | None, options: Any
) -> tuple[dict[str, Any], dict[str, str]]:
    body = {"timestamp": timestamp, "vehicles": vehicle_dicts(vehicles), **options}
    if session_id is None:
        return body, {}
    return {"session_id": session_id, **body}, {SESSION_HEADER: session_id}


def _check_timeout(timeout_s: float) -> float:
    if not 0 < timeout_s < math.inf:  # 0 failed every request, NaN crashed in anyio
        raise ValueError(f"timeout must be a positive number of seconds, not {timeout_s}")
    return timeout_s


class CitfClient:
    """Sync client of one citf service (``with CitfClient(url) as client: ...``)."""

    def __init__(
        self, url: str, *, api_key: str | None = None, timeout_s: float = 10.0,
        limits: httpx.Limits | None = None, http_transport: httpx.BaseTransport | None = None,
        compress: bool = False,
    ) -> None:  # fmt: skip
        """``http_transport``: httpx's, e.g. ``httpx.MockTransport`` in tests."""
        self.url, self.timeout_s = check_url(url), _check_timeout(timeout_s)
        self.headers = _headers(api_key, compress)
        self.http = httpx.Client(base_url=url, timeout=timeout_s, headers=self.headers,
                                 transport=http_transport,
                                 limits=limits or DEFAULT_LIMITS)  # fmt: skip

    def predict(
        self, timestamp: float, vehicles: Sequence[VehicleLike], *,
        session_id: str | None = None, **options: Any,
    ) -> Prediction:  # fmt: skip
        """One snapshot (``options``: ``targets``, ``max_paths``, ...); CitfError if refused."""
        body, headers = _predict_body(timestamp, vehicles, session_id, options)
        started = time.perf_counter()
        try:
            r = self.http.post(PREDICT_PATH, json=body, headers=headers)
        except httpx.TransportError as exc:
            raise CitfError(None, f"{type(exc).__name__} from {self.url}") from exc
        return typed(http_answer(r, time.perf_counter() - started))

    def session(
        self, session_id: str | None = None, *, transport: TransportName = "http", **options: Any
    ) -> Session:
        """A session (a fresh id unless given), over HTTP or one WebSocket."""
        sid = session_id or f"citf-{uuid.uuid4().hex[:12]}"
        if transport == "ws":
            ws = SyncWsTransport(stream_url(self.url, sid), sid, self.timeout_s, self.headers)
            return Session(self.http, sid, ws, **options)
        return Session(self.http, sid, SyncHttpTransport(self.http, sid), **options)

    def session_info(self, session_id: str) -> SessionInfo | None:
        """What the serving replica knows of a session; None when it does not know it."""
        r = self.http.get(f"/v1/sessions/{session_id}", headers={SESSION_HEADER: session_id})
        return _session_info(r)

    def model(self) -> dict[str, Any]:
        """``GET /v1/model``: name, version, manifest."""
        return _json(self.http.get("/v1/model"))

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> CitfClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class AsyncCitfClient:
    """Async client of one citf service (``async with AsyncCitfClient(url) as client``)."""

    def __init__(
        self, url: str, *, api_key: str | None = None, timeout_s: float = 10.0,
        limits: httpx.Limits | None = None,
        http_transport: httpx.AsyncBaseTransport | None = None, compress: bool = False,
    ) -> None:  # fmt: skip
        """``http_transport``: httpx's, e.g. ``httpx.ASGITransport(app)`` for an in-process
        app."""
        self.url, self.timeout_s = check_url(url), _check_timeout(timeout_s)
        self.headers = _headers(api_key, compress)
        self.http = httpx.AsyncClient(base_url=url, timeout=timeout_s, headers=self.headers,
                                      transport=http_transport,
                                      limits=limits or DEFAULT_LIMITS)  # fmt: skip

    async def predict(
        self, timestamp: float, vehicles: Sequence[VehicleLike], *,
        session_id: str | None = None, **options: Any,
    ) -> Prediction:  # fmt: skip
        """One snapshot (``options``: ``targets``, ``max_paths``, ...); CitfError if refused."""
        body, headers = _predict_body(timestamp, vehicles, session_id, options)
        started = time.perf_counter()
        try:
            r = await self.http.post(PREDICT_PATH, json=body, headers=headers)
        except httpx.TransportError as exc:
            raise CitfError(None, f"{type(exc).__name__} from {self.url}") from exc
        return typed(http_answer(r, time.perf_counter() - started))

    def session(
        self, session_id: str | None = None, *, transport: TransportName = "http", **options: Any
    ) -> AsyncSession:
        """A session (a fresh id unless given), over HTTP or one WebSocket."""
        sid = session_id or f"citf-{uuid.uuid4().hex[:12]}"
        if transport == "ws":
            ws = WsTransport(stream_url(self.url, sid), sid, self.timeout_s, self.headers)
            return AsyncSession(self.http, sid, ws, **options)
        return AsyncSession(self.http, sid, HttpTransport(self.http, sid), **options)

    async def session_info(self, session_id: str) -> SessionInfo | None:
        """What the serving replica knows of a session; None when it does not know it."""
        headers = {SESSION_HEADER: session_id}
        return _session_info(await self.http.get(f"/v1/sessions/{session_id}", headers=headers))

    async def model(self) -> dict[str, Any]:
        """``GET /v1/model``: name, version, manifest."""
        return _json(await self.http.get("/v1/model"))

    async def aclose(self) -> None:
        await self.http.aclose()

    async def __aenter__(self) -> AsyncCitfClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


def _session_info(r: httpx.Response) -> SessionInfo | None:
    if r.status_code == 404:
        return None
    return SessionInfo.model_validate(_json(r))


def _json(r: httpx.Response) -> dict[str, Any]:
    answer = http_answer(r, 0.0)
    if answer.status != 200 or answer.body is None:
        raise CitfError.from_answer(answer.status, answer.body, f"HTTP {answer.status}")
    return answer.body
