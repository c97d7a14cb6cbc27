"""``Annotated`` dependency aliases: route handlers declare what they use."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Header, Request

from service.api.schemas import PredictRequest
from service.inference.admission import Admission
from service.metrics import ServiceMetrics
from service.predictor import Predictor
from service.session import InputError
from service.session.store import SessionStore
from service.tenants import KeyRing


class SessionHeaderError(InputError):
    """``X-Session-Id`` names another session than the request (400): the load balancer
    routes by the header, the service by the body, path or query, so they must agree."""

    kind = "session_id_mismatch"
    status = 400


def check_session_header(header: str | None, session_id: str | None, where: str) -> None:
    """SessionHeaderError unless an ``X-Session-Id`` header, if sent, is ``session_id``
    (``where``: the request's own field, e.g. "the body's session_id")."""
    if header is not None and header != session_id:
        raise SessionHeaderError(
            "session_id",
            f"the X-Session-Id header {header!r} differs from {where} {session_id!r}",
        )


def request_targets(body: PredictRequest) -> int:
    """The most targets the request can hand the model (its targets, else its vehicles):
    what admission counts it for."""
    return len(body.targets) if body.targets is not None else len(body.vehicles)


# The dependencies are ``async``: FastAPI runs a plain ``def`` one in its thread pool, a hop
# per dependency and request that cost the event loop more than the lookups themselves.
async def _predictor(request: Request) -> Predictor:
    return request.app.state.predictor


async def _store(request: Request) -> SessionStore:
    return request.app.state.store


async def _metrics(request: Request) -> ServiceMetrics:
    return request.app.state.metrics


async def _admission(request: Request) -> Admission:
    return request.app.state.admission


async def _keys(request: Request) -> KeyRing:
    return request.app.state.keys


async def _session_header(x_session_id: Annotated[str | None, Header()] = None) -> str | None:
    return x_session_id


PredictorDep = Annotated[Predictor, Depends(_predictor)]
StoreDep = Annotated[SessionStore, Depends(_store)]
MetricsDep = Annotated[ServiceMetrics, Depends(_metrics)]
SessionHeaderDep = Annotated[str | None, Depends(_session_header)]
AdmissionDep = Annotated[Admission, Depends(_admission)]
KeysDep = Annotated[KeyRing, Depends(_keys)]
