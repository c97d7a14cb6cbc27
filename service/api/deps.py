"""``Annotated`` dependency aliases: route handlers declare what they use."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from service.metrics import ServiceMetrics
from service.predictor import Predictor
from service.session.store import SessionStore


def _predictor(request: Request) -> Predictor:
    return request.app.state.predictor


def _store(request: Request) -> SessionStore:
    return request.app.state.store


def _metrics(request: Request) -> ServiceMetrics:
    return request.app.state.metrics


PredictorDep = Annotated[Predictor, Depends(_predictor)]
StoreDep = Annotated[SessionStore, Depends(_store)]
MetricsDep = Annotated[ServiceMetrics, Depends(_metrics)]
