"""JSON contract of the API (names after Autoware's PredictedObjects); SI units."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StringConstraints,
    Tag,
    field_validator,
)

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


def _id_kind(value: Any) -> str | None:
    """Which member of VehicleKey validates ``value``: errors then name that member's limits
    (an empty string gets "at least 1 character", not "a valid integer")."""
    if isinstance(value, str):
        return "str"
    if isinstance(value, int) and not isinstance(value, bool):
        return "int"
    return None


# Integer ids are bounded to int64: what the JSON encoder and the feature arrays hold.
VehicleKey = Annotated[
    Annotated[Annotated[StrictInt, Field(ge=-(2**63), le=2**63 - 1)], Tag("int")]
    | Annotated[Annotated[str, StringConstraints(min_length=1, max_length=64)], Tag("str")],
    Discriminator(
        _id_kind,
        custom_error_type="int_or_string",
        custom_error_message="Input should be an integer or a string of 1 to 64 characters",
    ),
]


def _addressable(session_id: str) -> str:
    """Refuse the dot segments: clients resolve /v1/sessions/.. to /v1/, never the session."""
    if session_id in (".", ".."):
        raise ValueError(f"{session_id!r} cannot be addressed in a URL path (/v1/sessions/ID)")
    return session_id


SessionId = Annotated[
    str,
    StringConstraints(pattern=r"^[A-Za-z0-9._:-]{1,128}$"),
    AfterValidator(_addressable),
]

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
            vehicle_id=vehicle_id, x_m=self.x, y_m=self.y, vx_mps=self.vx, vy_mps=self.vy,
            ax_mps2=self.ax, ay_mps2=self.ay, heading_rad=self.heading,
        )  # fmt: skip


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
            vehicle_id=self.id, x_m=self.x, y_m=self.y, vx_mps=self.vx, vy_mps=self.vy,
            ax_mps2=self.ax, ay_mps2=self.ay, heading_rad=self.heading,
            length_m=self.length, width_m=self.width,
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
    max_paths: int | None = Field(
        default=None,
        ge=1,
        le=64,
        description="only the k most probable paths of each object, most probable first "
        "(default: every mode, in the model's mode order); at most the model's modes",
    )
    kinematic_fallback: StrictBool = Field(
        default=True,
        description="targets without the model's 3 s of history get a kinematic path "
        '(source "kinematic"); false: only the model\'s predictions, the others pending',
    )

    @field_validator("vehicles")
    @classmethod
    def _one_form_per_id(cls, vehicles: list[Vehicle]) -> list[Vehicle]:
        """Refuse ids 1 and "1" in one snapshot: clients that write ids as text mean one
        vehicle, and two tracks with one printed id cannot be told apart in the answer."""
        seen: dict[str, int | str] = {}
        for v in vehicles:
            other = seen.setdefault(str(v.id), v.id)
            if type(other) is not type(v.id):
                raise ValueError(f"ids {other!r} and {v.id!r} are one vehicle; send one form")
        return vehicles


class PathPoint(BaseModel):
    t: float = Field(description="s after the snapshot's timestamp")
    x: float
    y: float
    sigma_x: float
    sigma_y: float
    rho: float


class PredictedPath(BaseModel):
    confidence: float
    lateral: str | None = Field(description="the path's lateral maneuver; null: unknown")
    longitudinal: str | None = Field(description="its longitudinal maneuver; null: unknown")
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
    source: Literal["model", "kinematic"] = Field(
        description="model: CITF from 3 s of history; kinematic: constant velocity from the "
        "latest state (docs/service.md)"
    )
    maneuver_probabilities: ManeuverProbabilities | None = Field(
        description="null for a kinematic path: the maneuver is unknown"
    )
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
    pending: list[int | str] = Field(description="targets without any prediction in this answer")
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
