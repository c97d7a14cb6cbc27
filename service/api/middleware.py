"""Pure ASGI middleware: body size limit (413), admission (503), request metrics, the
replica header."""

from __future__ import annotations

import time

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.api.errors import error_body
from service.api.json import dumps
from service.metrics import ServiceMetrics
from service.session import InputError


class BodyLimit:
    """Refuse HTTP bodies over ``max_bytes`` with 413, by header or by counting chunks."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await _too_large(send, self.max_bytes)
            return
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                break
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            more = message.get("more_body", False)
            if size > self.max_bytes:
                await _too_large(send, self.max_bytes)
                return
        body = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)


async def _too_large(send: Send, max_bytes: int) -> None:
    payload = dumps(error_body("too_large", "body", f"larger than {max_bytes} bytes")).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(payload))]
    await send({"type": "http.response.start", "status": 413, "headers": headers})
    await send({"type": "http.response.body", "body": payload})


class RequestMetrics:
    """Latency histogram by route template and status, the request counter, and the
    requests by tenant (the name the auth dependency leaves in the request's state)."""

    def __init__(self, app: ASGIApp, metrics: ServiceMetrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started, status = time.perf_counter(), 500

        async def send_status(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            await send(message)

        try:
            await self.app(scope, receive, send_status)
        finally:
            route = _route(scope)
            self.metrics.requests.labels(route=route).inc()
            self.metrics.request_seconds.labels(route=route, status=str(status)).observe(
                time.perf_counter() - started
            )
            if status >= 500:
                self.metrics.errors.labels(kind=f"http_{status}").inc()
            tenant = scope.get("state", {}).get("tenant")
            if tenant is not None:
                self.metrics.tenant_requests.labels(tenant=tenant, status=str(status)).inc()


def _route(scope: Scope) -> str:
    route = scope.get("route")
    return getattr(route, "path", None) or "unmatched"


class ReplicaHeader:
    """``X-Replica: name`` on every HTTP answer and WebSocket accept (which replica served)."""

    def __init__(self, app: ASGIApp, name: str) -> None:
        self.app = app
        self.header = (b"x-replica", name.encode())

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return

        async def send_named(message: Message) -> None:
            if message["type"] in ("http.response.start", "websocket.accept"):
                message = {**message, "headers": [*message.get("headers", []), self.header]}
            await send(message)

        await self.app(scope, receive, send_named)


class AdmissionGate:
    """Refuse ``POST /v1/predict`` with 503 before its body is parsed when the expected
    wait is already over the deadline: under overload a refusal then costs the event loop
    next to nothing (the route checks again, and counts the request's targets)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        admission = getattr(scope["app"].state, "admission", None) if "app" in scope else None
        if (
            admission is None
            or scope["type"] != "http"
            or scope["method"] != "POST"
            or scope["path"] != "/v1/predict"
        ):
            await self.app(scope, receive, send)
            return
        try:
            admission.check()
        except InputError as exc:
            scope["app"].state.metrics.errors.labels(kind=exc.kind).inc()
            headers = getattr(exc, "headers", {})
            await _send_error(send, exc.status, exc.kind, exc.field, exc.message, headers)
            return
        await self.app(scope, receive, send)


async def _send_error(
    send: Send, status: int, kind: str, field: str, message: str, extra: dict[str, str]
) -> None:
    payload = dumps(error_body(kind, field, message)).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(payload))]
    headers += [(k.lower().encode(), v.encode()) for k, v in extra.items()]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": payload})
