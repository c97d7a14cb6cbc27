"""The Python client of the citf prediction service (docs/client.md).

Sync (:class:`CitfClient`) and async (:class:`AsyncCitfClient`), over HTTP or the
WebSocket stream, with typed snapshots and answers and the replica-failover resume that
``citf replay`` uses. It needs only the ``service`` extra's httpx, websockets and pydantic
and imports neither the server (``service``) nor the model library (``citf_core``).
"""

from citf_client.client import AsyncCitfClient, CitfClient
from citf_client.errors import CitfError
from citf_client.models import (
    HistoryPoint,
    PathPoint,
    PredictedObject,
    PredictedPath,
    Prediction,
    SessionInfo,
    Vehicle,
)
from citf_client.session import AsyncSession, Session
from citf_client.transport import Answer

__all__ = [
    "Answer",
    "AsyncCitfClient",
    "AsyncSession",
    "CitfClient",
    "CitfError",
    "HistoryPoint",
    "PathPoint",
    "PredictedObject",
    "PredictedPath",
    "Prediction",
    "Session",
    "SessionInfo",
    "Vehicle",
]
