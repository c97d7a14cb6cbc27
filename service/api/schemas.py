"""JSON contract of the API (names after Autoware's PredictedObjects); SI units."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StringConstraints

from service.session import Observation
from service.session.validate import MAX_ACCEL_MPS2, MAX_SPEED_MPS

# StrictFloat: JSON integers are numbers too, but strings ("5") and booleans are refused
Coordinate = Annotated[StrictFloat, Field(ge=-1e7, le=1e7, description="m, world frame")]
Speed = Annotated[
    StrictFloat, Field(ge=-MAX_SPEED_MPS, le=MAX_SPEED_MPS, description="m/s, world frame")
]
Accel = Annotated[
    StrictFloat, Field(ge=-MAX_ACCEL_MPS2, le=MAX_ACCEL_MPS2, description="m/s^2, world frame")
]
Heading = Annotated[StrictFloat, Field(ge=-1e3, le=1e3, description="rad, from the world x axis")]
Size = Annotated[StrictFloat, Field(gt=0, le=100, description="m")]
Time = Annotated[StrictFloat, Field(ge=0, le=1e10, description="s")]
# Integer ids are bounded to int64: what the JSON encoder and the feature arrays hold.
VehicleKey = (
    Annotated[StrictInt, Field(ge=-(2**63), le=2**63 - 1)]
    | Annotated[str, StringConstraints(min_length=1, max_length=64)]
)
SessionId = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9._:-]{1,128}$")]

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False)


class _Motion(BaseModel):
    model_config = _STRICT
    x: Coordinate
    y: Coordinate
    vx: Speed | None = None
    vy: Speed | None = None
    ax: Accel | None = None
    ay: Accel | None = None
    heading: Heading | None = None


class HistoryPoint(_Motion):
    """A past observation of one vehicle (stateless mode)."""

    t: Time

    def observation(self, vehicle_id: int | str) -> Observation:
        return Observation(
            vehicle_id, self.x, self.y, self.vx, self.vy, self.ax, self.ay, self.heading
        )


class Vehicle(_Motion):
    """One perceived vehicle now; velocities and accelerations are derived when absent."""

    id: VehicleKey
    length: Size | None = None
    width: Size | None = None
    history: list[HistoryPoint] | None = Field(
        None, description="recent past, oldest first (stateless mode or resuming a session)"
    )

    def current(self) -> Observation:
        return Observation(
            self.id, self.x, self.y, self.vx, self.vy, self.ax, self.ay, self.heading,
            self.length, self.width,
        )  # fmt: skip


class PredictRequest(BaseModel):
    """One snapshot of the scene."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        json_schema_extra={
            "examples": [
                {
                    "session_id": "av-17",
                    "timestamp": 12.4,
                    "frame_id": "map",
                    "vehicles": [
                        {"id": 1, "x": 10.0, "y": 2.0, "vx": 20.0, "vy": 0.0},
                        {"id": 2, "x": 40.0, "y": 5.5, "heading": 0.02},
                    ],
                }
            ]
        },
    )
    session_id: SessionId | None = None
    timestamp: Time
    frame_id: Annotated[str, StringConstraints(min_length=1, max_length=64)] = "map"
    vehicles: list[Vehicle]
    targets: list[VehicleKey] | None = None


class PathPoint(BaseModel):
    t: float = Field(description="s after the snapshot's timestamp")
    x: float
    y: float
    sigma_x: float
    sigma_y: float
    rho: float


class PredictedPath(BaseModel):
    confidence: float
    lateral: str
    longitudinal: str
    time_step: float
    path: list[PathPoint]


class LateralProbabilities(BaseModel):
    keep: float
    left: float
    right: float


class LongitudinalProbabilities(BaseModel):
    accelerate: float
    brake: float
    constant: float


class ManeuverProbabilities(BaseModel):
    lateral: LateralProbabilities
    longitudinal: LongitudinalProbabilities


class ObjectFlags(BaseModel):
    interpolated: bool = Field(description="part of the history was filled across a gap")
    track_restarted: bool = Field(description="this snapshot restarted the vehicle's track")


class PredictedObject(BaseModel):
    object_id: int | str
    maneuver_probabilities: ManeuverProbabilities
    predicted_paths: list[PredictedPath]
    flags: ObjectFlags


class Header(BaseModel):
    stamp: float
    frame_id: str


class ModelRef(BaseModel):
    name: str
    version: str


class Timing(BaseModel):
    features_ms: float
    queue_ms: float
    inference_ms: float
    total_ms: float


class PredictResponse(BaseModel):
    header: Header
    model: ModelRef
    session_id: str | None
    objects: list[PredictedObject]
    pending: list[int | str]
    timing: Timing


class SessionInfo(BaseModel):
    session_id: str
    vehicles: int
    vehicle_ids: list[int | str]
    last_timestamp: float | None
    snapshots: int


class ErrorDetail(BaseModel):
    kind: str
    field: str
    message: str


class ErrorResponse(BaseModel):
    error: ErrorDetail
