"""One error body for every 4xx: ``{"error": {"kind", "field", "message"}}``."""

from __future__ import annotations

from typing import Any

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from service.session import InputError

# pydantic names the member of a union that failed in the location; they are not fields.
_UNION_TAGS = (
    "int",
    "str",
    "constrained-int",
    "constrained-str",
    "function-after[_not_empty(), str]",
)


def field_path(loc: tuple[Any, ...] | list[Any], extra: bool = False) -> str:
    """('body', 'vehicles', 3, 'x') -> 'vehicles[3].x' (the body prefix dropped). With
    ``extra`` (an unknown key) the last part is the key itself, whatever its name, even
    one of the union member names the path leaves out."""
    parts = list(loc[1:] if loc and loc[0] in ("body", "query", "path") else loc)
    out = ""
    for i, part in enumerate(parts):
        if isinstance(part, int):
            out += f"[{part}]"
        elif part not in _UNION_TAGS or (extra and i == len(parts) - 1):
            out += f".{part}" if out else str(part)
    return out or "body"


def error_body(kind: str, field: str, message: str) -> dict[str, Any]:
    return {"error": {"kind": kind, "field": field, "message": f"{field}: {message}"}}


def validation_body(exc: ValidationError | RequestValidationError) -> dict[str, Any]:
    """The first pydantic error, as an error body naming its field."""
    first = exc.errors()[0]
    loc = tuple(first.get("loc", ()))
    if first.get("type") == "json_invalid":
        return error_body("malformed_json", "body", f"not valid JSON: {first.get('msg')}")
    extra = first.get("type") == "extra_forbidden"
    return error_body("invalid_input", field_path(loc, extra), str(first.get("msg")))


async def on_validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    _count(request, "invalid_input")
    return JSONResponse(validation_body(exc), status_code=422)


async def on_input_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, InputError)
    _count(request, exc.kind)
    headers = {"Retry-After": "1"} if exc.status == 429 else None
    return JSONResponse(
        error_body(exc.kind, exc.field, exc.message), status_code=exc.status, headers=headers
    )


# Starlette's own refusals (routing, a body it cannot read) in the same error body
_HTTP_ERRORS = {
    400: ("malformed_json", "body"),
    404: ("not_found", "path"),
    405: ("method_not_allowed", "method"),
}


async def on_http_error(request: Request, exc: Exception) -> JSONResponse:
    """A Starlette HTTPException (404 for an unknown path, 405, 400 for a body that cannot
    be read: not UTF-8, compressed) as ``{"error": {...}}``, its status and headers kept."""
    assert isinstance(exc, HTTPException)
    kind, field = _HTTP_ERRORS.get(exc.status_code, ("http_error", "request"))
    message = {404: f"no route {request.url.path}", 405: f"{request.method} is not allowed here"}
    _count(request, kind)
    return JSONResponse(
        error_body(kind, field, message.get(exc.status_code, str(exc.detail))),
        status_code=exc.status_code,
        headers=exc.headers,
    )


def _count(request: Request, kind: str) -> None:
    metrics = getattr(request.app.state, "metrics", None)
    if metrics is not None:
        metrics.errors.labels(kind=kind).inc()
