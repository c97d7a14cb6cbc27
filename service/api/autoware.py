"""JSON contract of ``/v1/predict/autoware``: Autoware's ``autoware_perception_msgs``
TrackedObjects in and PredictedObjects out, field for field (docs/autoware.md), plus the
service's own options and a ``citf`` block beside the message. SI units, ROS frames."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt

from service.api.schemas import (
    ManeuverProbabilities,
    ModelRef,
    ObjectFlags,
    SessionId,
    Timing,
)

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False)

Coordinate = Annotated[StrictFloat, Field(ge=-1e7, le=1e7, description="m")]
Unit = Annotated[StrictFloat, Field(ge=-1.0, le=1.0)]
Rate = Annotated[StrictFloat, Field(ge=-1e3, le=1e3, description="m/s, m/s^2 or rad/s")]
Probability = Annotated[StrictFloat, Field(ge=0.0, le=1.0)]
UInt8 = Annotated[StrictInt, Field(ge=0, le=255)]
Covariance = Annotated[
    list[StrictFloat],
    Field(min_length=36, max_length=36, description="6 x 6 row-major, echoed back unread"),
]
_ZEROS_36 = [0.0] * 36


class Time(BaseModel):
    """builtin_interfaces/Time."""

    model_config = _STRICT
    sec: Annotated[StrictInt, Field(ge=0, le=2**31 - 1)]
    nanosec: Annotated[StrictInt, Field(ge=0, le=999_999_999)]


class Duration(BaseModel):
    """builtin_interfaces/Duration."""

    sec: int
    nanosec: int


class Header(BaseModel):
    """std_msgs/Header."""

    model_config = _STRICT
    stamp: Time
    frame_id: Annotated[str, Field(min_length=1, max_length=64)] = "map"


class UUID(BaseModel):
    """unique_identifier_msgs/UUID: 16 bytes as numbers 0-255."""

    model_config = _STRICT
    uuid: Annotated[list[UInt8], Field(min_length=16, max_length=16)]


class ObjectClassification(BaseModel):
    """label: UNKNOWN 0, CAR 1, TRUCK 2, BUS 3, TRAILER 4, MOTORCYCLE 5, BICYCLE 6,
    PEDESTRIAN 7 (echoed back; the model was trained on road vehicles)."""

    model_config = _STRICT
    label: UInt8
    probability: Probability


class Point(BaseModel):
    model_config = _STRICT
    x: Coordinate
    y: Coordinate
    z: Coordinate = 0.0


class Quaternion(BaseModel):
    model_config = _STRICT
    x: Unit = 0.0
    y: Unit = 0.0
    z: Unit = 0.0
    w: Unit = 1.0


class Pose(BaseModel):
    model_config = _STRICT
    position: Point
    orientation: Quaternion = Quaternion()


class PoseWithCovariance(BaseModel):
    model_config = _STRICT
    pose: Pose
    covariance: Covariance = _ZEROS_36


class Vector3(BaseModel):
    model_config = _STRICT
    x: Rate = 0.0
    y: Rate = 0.0
    z: Rate = 0.0


class Twist(BaseModel):
    model_config = _STRICT
    linear: Vector3 = Vector3()
    angular: Vector3 = Vector3()


class TwistWithCovariance(BaseModel):
    model_config = _STRICT
    twist: Twist = Twist()
    covariance: Covariance = _ZEROS_36


class Accel(BaseModel):
    model_config = _STRICT
    linear: Vector3 = Vector3()
    angular: Vector3 = Vector3()


class AccelWithCovariance(BaseModel):
    model_config = _STRICT
    accel: Accel = Accel()
    covariance: Covariance = _ZEROS_36


class TrackedObjectKinematics(BaseModel):
    """Twist and acceleration in the object's frame (x forward); orientation_availability:
    UNAVAILABLE 0, SIGN_UNKNOWN 1, AVAILABLE 2 (only 2 sends the heading on). Without
    ``acceleration_with_covariance`` the service derives the acceleration."""

    model_config = _STRICT
    pose_with_covariance: PoseWithCovariance
    twist_with_covariance: TwistWithCovariance = TwistWithCovariance()
    acceleration_with_covariance: AccelWithCovariance | None = None
    orientation_availability: Annotated[StrictInt, Field(ge=0, le=2)] = 2
    is_stationary: StrictBool = False


class Point32(BaseModel):
    model_config = _STRICT
    x: Coordinate
    y: Coordinate
    z: Coordinate = 0.0


class Polygon(BaseModel):
    model_config = _STRICT
    points: Annotated[list[Point32], Field(max_length=64)] = []


class Dimensions(BaseModel):
    """Shape dimensions, m: x length (a cylinder's diameter), y width, z height."""

    model_config = _STRICT
    x: Annotated[StrictFloat, Field(ge=0, le=100)] = 0.0
    y: Annotated[StrictFloat, Field(ge=0, le=100)] = 0.0
    z: Annotated[StrictFloat, Field(ge=0, le=100)] = 0.0


class Shape(BaseModel):
    """type: BOUNDING_BOX 0, CYLINDER 1, POLYGON 2; echoed back."""

    model_config = _STRICT
    type: Annotated[StrictInt, Field(ge=0, le=2)] = 0
    footprint: Polygon = Polygon()
    dimensions: Dimensions = Dimensions()


class TrackedObject(BaseModel):
    model_config = _STRICT
    object_id: UUID
    existence_probability: Probability = 1.0
    classification: Annotated[list[ObjectClassification], Field(max_length=16)] = []
    kinematics: TrackedObjectKinematics
    shape: Shape = Shape()


class AutowarePredictRequest(BaseModel):
    """A TrackedObjects message (header, objects) and the options of /v1/predict."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    session_id: SessionId | None = None
    max_paths: int | None = Field(default=None, ge=1, le=64)
    kinematic_fallback: StrictBool = True
    header: Header
    objects: list[TrackedObject]


class PredictedPath(BaseModel):
    """path[i] is at header.stamp + i * time_step; path[0] is the object's pose now."""

    path: list[Pose]
    time_step: Duration
    confidence: float


class PredictedObjectKinematics(BaseModel):
    initial_pose_with_covariance: PoseWithCovariance
    initial_twist_with_covariance: TwistWithCovariance
    initial_acceleration_with_covariance: AccelWithCovariance
    predicted_paths: list[PredictedPath]


class PredictedObject(BaseModel):
    object_id: UUID
    existence_probability: float
    classification: list[ObjectClassification]
    kinematics: PredictedObjectKinematics
    shape: Shape


class CitfObject(BaseModel):
    """What the message has no field for, per object (same order as ``objects``)."""

    source: Literal["model", "kinematic"] | None = Field(description="null: pending")
    maneuver_probabilities: ManeuverProbabilities | None
    flags: ObjectFlags | None


class CitfExtras(BaseModel):
    model: ModelRef
    session_id: str | None
    objects: list[CitfObject]
    pending: list[UUID]
    timing: Timing


class AutowarePredictResponse(BaseModel):
    """A PredictedObjects message (header, objects: every request object, in its order)
    and the service's ``citf`` block."""

    header: Header
    objects: list[PredictedObject]
    citf: CitfExtras
