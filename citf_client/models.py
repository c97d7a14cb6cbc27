"""Typed snapshots and answers of the compact JSON form (docs/service.md); SI units.

The client checks only types: the service validates values and answers a 4xx naming the
field (:class:`~citf_client.errors.CitfError`). Answer models keep fields they do not
name (``extra="allow"``), so a newer service's additions reach the caller.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import BaseModel, ConfigDict

VehicleId = int | str
_ANSWER = ConfigDict(extra="allow")


class HistoryPoint(BaseModel):
    """One past observation: time in s, position in m, optional velocity (m/s), yaw (rad)."""

    t: float
    x: float
    y: float
    vx: float | None = None
    vy: float | None = None
    heading: float | None = None


class Vehicle(BaseModel):
    """One vehicle of a snapshot, world frame; ``history`` rebuilds a session that has none."""

    model_config = ConfigDict(extra="allow")

    id: VehicleId
    x: float
    y: float
    vx: float | None = None
    vy: float | None = None
    ax: float | None = None
    ay: float | None = None
    heading: float | None = None
    length: float | None = None
    width: float | None = None
    history: list[HistoryPoint] | None = None


class PathPoint(BaseModel):
    """A Gaussian of one path step: ``t`` s after the stamp, mean (m), sigmas (m), rho."""

    model_config = _ANSWER

    t: float
    x: float
    y: float
    sigma_x: float | None = None
    sigma_y: float | None = None
    rho: float | None = None


class PredictedPath(BaseModel):
    """One maneuver's path and its probability."""

    model_config = _ANSWER

    confidence: float
    lateral: str | None = None
    longitudinal: str | None = None
    time_step: float | None = None
    path: list[PathPoint]


class PredictedObject(BaseModel):
    """The prediction of one target."""

    model_config = _ANSWER

    object_id: VehicleId
    source: str = "model"  # "kinematic": a constant-velocity path before 3 s of history
    maneuver_probabilities: dict[str, Any] | None = None  # None: unknown (kinematic)
    predicted_paths: list[PredictedPath]
    flags: dict[str, Any] = {}

    def most_likely(self) -> PredictedPath:
        """The path of the highest confidence."""
        return max(self.predicted_paths, key=lambda p: p.confidence)


class Prediction(BaseModel):
    """The answer to one snapshot: ``objects`` predicted, ``pending`` not (yet) predictable."""

    model_config = _ANSWER

    header: dict[str, Any] = {}
    model: dict[str, Any] = {}
    session_id: str | None = None
    objects: list[PredictedObject] = []
    pending: list[VehicleId] = []
    timing: dict[str, float] = {}

    def by_model(self) -> list[PredictedObject]:
        """The objects the model predicted (not the kinematic fallback's)."""
        return [o for o in self.objects if o.source == "model"]

    def get(self, object_id: VehicleId) -> PredictedObject | None:
        """The prediction of ``object_id``, or None when it is pending or absent."""
        return next((o for o in self.objects if o.object_id == object_id), None)


class SessionInfo(BaseModel):
    """``GET /v1/sessions/{id}``: what the replica that answered knows of the session."""

    model_config = _ANSWER

    session_id: str
    vehicles: int
    vehicle_ids: list[VehicleId] = []
    last_timestamp: float | None = None
    snapshots: int = 0


VehicleLike = Vehicle | Mapping[str, Any]


def vehicle_dicts(vehicles: Sequence[VehicleLike]) -> list[dict[str, Any]]:
    """The JSON form of ``vehicles``; plain mappings pass as they are (no copy of fields)."""
    return [
        v.model_dump(exclude_none=True) if isinstance(v, Vehicle) else dict(v) for v in vehicles
    ]
