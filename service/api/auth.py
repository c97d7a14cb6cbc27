"""Who a request is: the bearer key's tenant (401 without a known key) and its request
rate (429); for a WebSocket also its ``Origin``, all checked before the socket is accepted.

/healthz, /readyz and /metrics declare no tenant and so stay open (probes, Prometheus).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request, WebSocket
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from service.api.errors import error_body
from service.session import InputError
from service.tenants import KeyRing, RateLimiter, Tenant

_BEARER = HTTPBearer(
    auto_error=False,
    description="An API key (docs/service.md, Security model); none in the open mode.",
)


class ForbiddenOriginError(InputError):
    """A browser WebSocket from an origin not in ``CITF_WS_ORIGINS`` (403)."""

    kind = "forbidden_origin"
    status = 403


def authenticate(keys: KeyRing, limiter: RateLimiter, authorization: str | None) -> Tenant:
    """The tenant of the ``Authorization`` header, one request of its rate spent."""
    tenant = keys.authenticate(authorization)
    limiter.take(tenant)
    return tenant


async def _tenant(
    request: Request,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_BEARER)],
) -> Tenant:
    state = request.app.state
    header = f"{bearer.scheme} {bearer.credentials}" if bearer is not None else None
    tenant = authenticate(state.keys, state.limiter, header)
    request.state.tenant = tenant.name  # the metrics middleware labels the answer with it
    return tenant


TenantDep = Annotated[Tenant, Depends(_tenant)]


def origin_allowed(origin: str | None, allowed: list[str]) -> bool:
    """Whether a WebSocket's ``Origin`` may connect: none sent (not a browser), ``*`` in
    the list, or the origin itself (case and a trailing slash aside)."""
    if origin is None or "*" in allowed:
        return True
    return origin.rstrip("/").lower() in {a.lower() for a in allowed}


async def websocket_tenant(websocket: WebSocket) -> Tenant | None:
    """The tenant of a WebSocket's upgrade request; None once it has been refused with an
    HTTP answer (403 origin, 401 key, 429 rate), the socket never accepted."""
    state = websocket.app.state
    try:
        origin = websocket.headers.get("origin")
        if not origin_allowed(origin, state.settings.ws_origins):
            raise ForbiddenOriginError("origin", f"{origin!r} is not an allowed origin")
        return authenticate(state.keys, state.limiter, websocket.headers.get("authorization"))
    except InputError as exc:
        state.metrics.errors.labels(kind=exc.kind).inc()
        await websocket.send_denial_response(refusal_response(exc))
        return None


def refusal_response(exc: InputError) -> JSONResponse:
    """The error body of ``exc`` with the headers it carries (WWW-Authenticate,
    Retry-After)."""
    body = error_body(exc.kind, exc.field, exc.message)
    return JSONResponse(body, status_code=exc.status, headers=getattr(exc, "headers", None))


async def on_refusal(request: Request, exc: Exception) -> JSONResponse:
    """Exception handler of the refusals that carry headers (401, 429, 503)."""
    assert isinstance(exc, InputError)
    request.app.state.metrics.errors.labels(kind=exc.kind).inc()
    return refusal_response(exc)
