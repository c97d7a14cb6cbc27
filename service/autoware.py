"""Autoware's message forms to and from the compact contract (docs/autoware.md).

Small pure conversions (quaternion and yaw, body and world velocities, UUID and session
vehicle id, stamp and seconds) and the two mappings built from them: a TrackedObjects
request to a PredictRequest, and the compact answer to PredictedObjects.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
from pydantic import ValidationError

from service.api.autoware import AutowarePredictRequest, TrackedObject
from service.api.errors import field_path
from service.api.schemas import PredictRequest
from service.session import InputError

AVAILABLE = 2  # TrackedObjectKinematics.orientation_availability: the heading is known
# A path step shorter than this says nothing about the direction: the yaw before is kept.
MIN_STEP_M = 0.01


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad, about z, in (-pi, pi]) of the rotation (x, y, z, w): its z-y-x Euler
    angle, written so that any norm > 0 gives the same (the scale cancels)."""
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def quaternion_from_yaw(yaw_rad: np.ndarray) -> np.ndarray:
    """(...) yaws -> (..., 4) unit quaternions (x, y, z, w) of rotations about z."""
    half = 0.5 * np.asarray(yaw_rad, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)


def body_to_world(x: float, y: float, yaw_rad: float) -> tuple[float, float]:
    """A planar vector in the object's frame (x forward, y left) in the world frame."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * x - s * y, s * x + c * y


def world_to_body(x: float, y: float, yaw_rad: float) -> tuple[float, float]:
    """The inverse of :func:`body_to_world`."""
    return body_to_world(x, y, -yaw_rad)


def uuid_to_vehicle_id(uuid: list[int]) -> str:
    """16 bytes -> the session's vehicle id: 32 lowercase hex digits."""
    if len(uuid) != 16 or not all(0 <= b <= 255 for b in uuid):
        raise ValueError("a UUID is 16 numbers 0-255")
    return bytes(uuid).hex()


def vehicle_id_to_uuid(vehicle_id: str) -> list[int]:
    """The inverse of :func:`uuid_to_vehicle_id`."""
    raw = bytes.fromhex(vehicle_id)
    if len(raw) != 16:
        raise ValueError(f"{vehicle_id!r} is not 32 hex digits")
    return list(raw)


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    """builtin_interfaces/Time -> seconds."""
    return sec + nanosec * 1e-9


def duration_from_seconds(seconds: float) -> dict[str, int]:
    """Seconds -> builtin_interfaces/Duration (nanosec in [0, 1e9), sec floored)."""
    total = round(seconds * 1e9)
    sec, nanosec = divmod(total, 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def path_yaw_rad(xy_m: np.ndarray, yaw0_rad: float) -> np.ndarray:
    """(F + 1, 2) points starting now -> (F + 1,) yaw: the direction of the step into
    each point, the yaw before where the step is under MIN_STEP_M (standing), yaw0 first."""
    steps = np.diff(xy_m, axis=0)
    moving = np.linalg.norm(steps, axis=-1) >= MIN_STEP_M
    yaw = np.empty(len(xy_m))
    yaw[0] = yaw0_rad
    heading = np.arctan2(steps[:, 1], steps[:, 0])
    for i in range(1, len(xy_m)):
        yaw[i] = heading[i - 1] if moving[i - 1] else yaw[i - 1]
    return yaw


def keep_tables(table: np.ndarray) -> list[np.ndarray]:
    """The path renderer of the Autoware form: (P, F, 6) -> P (F, 6) tables, unrendered."""
    return list(table)


def to_predict_request(body: AutowarePredictRequest) -> PredictRequest:
    """The compact request of a TrackedObjects request; a value the compact contract
    refuses is an InputError naming the Autoware field."""
    stamp = body.header.stamp
    compact = {
        "session_id": body.session_id,
        "timestamp": stamp_to_seconds(stamp.sec, stamp.nanosec),
        "frame_id": body.header.frame_id,
        "vehicles": [_vehicle(o, j) for j, o in enumerate(body.objects)],
        "max_paths": body.max_paths,
        "kinematic_fallback": body.kinematic_fallback,
    }
    try:
        return PredictRequest.model_validate(compact)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise InputError(autoware_field(field_path(tuple(first["loc"]))), first["msg"]) from exc


def _vehicle(obj: TrackedObject, j: int) -> dict[str, Any]:
    """One compact vehicle: world-frame velocity and acceleration from the body frame."""
    kin = obj.kinematics
    pose = kin.pose_with_covariance.pose
    q = pose.orientation
    if q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w < 1e-12:
        raise InputError(
            f"objects[{j}].kinematics.pose_with_covariance.pose.orientation",
            "a quaternion of norm 0 is no rotation",
        )
    yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
    linear = kin.twist_with_covariance.twist.linear
    vx, vy = body_to_world(linear.x, linear.y, yaw)
    vehicle: dict[str, Any] = {
        "id": uuid_to_vehicle_id(obj.object_id.uuid), "x": pose.position.x, "y": pose.position.y,
        "vx": vx, "vy": vy, "heading": yaw if kin.orientation_availability == AVAILABLE else None,
    }  # fmt: skip
    if kin.acceleration_with_covariance is not None:
        accel = kin.acceleration_with_covariance.accel.linear
        vehicle["ax"], vehicle["ay"] = body_to_world(accel.x, accel.y, yaw)
    dims = obj.shape.dimensions
    if dims.x > 0:
        vehicle["length"] = dims.x
        vehicle["width"] = dims.y if dims.y > 0 else dims.x  # a cylinder gives its diameter
    return vehicle


_KINEMATICS = "kinematics."
_FIELDS = {
    "id": "object_id",
    "x": _KINEMATICS + "pose_with_covariance.pose.position.x",
    "y": _KINEMATICS + "pose_with_covariance.pose.position.y",
    "vx": _KINEMATICS + "twist_with_covariance.twist.linear",
    "vy": _KINEMATICS + "twist_with_covariance.twist.linear",
    "ax": _KINEMATICS + "acceleration_with_covariance.accel.linear",
    "ay": _KINEMATICS + "acceleration_with_covariance.accel.linear",
    "heading": _KINEMATICS + "pose_with_covariance.pose.orientation",
    "length": "shape.dimensions.x",
    "width": "shape.dimensions.y",
}
_VEHICLE_FIELD = re.compile(r"^vehicles\[(\d+)\](?:\.(\w+))?")
_VEHICLE_INDEX = re.compile(r"\bvehicles\[(\d+)\]")


def autoware_error(exc: InputError) -> InputError:
    """The same error (class, status, message) naming the Autoware request's fields."""
    message = _VEHICLE_INDEX.sub(r"objects[\1]", exc.message)
    return type(exc)(autoware_field(exc.field), message)


def autoware_field(compact: str) -> str:
    """A compact request's field path as the Autoware request's: ``vehicles[3].vx`` ->
    ``objects[3].kinematics.twist_with_covariance.twist.linear``, ``timestamp`` ->
    ``header.stamp`` (a world velocity comes from both body components)."""
    if compact == "timestamp":
        return "header.stamp"
    if compact == "frame_id":
        return "header.frame_id"
    match = _VEHICLE_FIELD.match(compact)
    if match is None:
        return "objects" + compact[len("vehicles") :] if compact.startswith("vehicles") else compact
    j, name = match.group(1), match.group(2)
    if name is None:
        return f"objects[{j}]"
    return f"objects[{j}].{_FIELDS.get(name, name)}"


def autoware_answer(body: AutowarePredictRequest, answer: dict[str, Any]) -> dict[str, Any]:
    """PredictedObjects (every request object, in its order; a pending one without paths)
    and the ``citf`` block, from the compact answer whose paths are (F, 6) tables."""
    by_id = {o["object_id"]: o for o in answer["objects"]}
    objects, extras = [], []
    for obj in body.objects:
        predicted = by_id.get(uuid_to_vehicle_id(obj.object_id.uuid))
        objects.append(_predicted_object(obj, predicted))
        extras.append(_extras(predicted))
    pending = [{"uuid": vehicle_id_to_uuid(str(vid))} for vid in answer["pending"]]
    return {
        "header": body.header.model_dump(),
        "objects": objects,
        "citf": {
            "model": answer["model"],
            "session_id": answer["session_id"],
            "objects": extras,
            "pending": pending,
            "timing": answer["timing"],
        },
    }


def _predicted_object(obj: TrackedObject, predicted: dict[str, Any] | None) -> dict[str, Any]:
    """One PredictedObject: the tracked object's fields echoed, its paths as poses."""
    kin = obj.kinematics
    accel = kin.acceleration_with_covariance
    paths = predicted["predicted_paths"] if predicted is not None else []
    return {
        "object_id": obj.object_id.model_dump(),
        "existence_probability": obj.existence_probability,
        "classification": [c.model_dump() for c in obj.classification],
        "kinematics": {
            "initial_pose_with_covariance": kin.pose_with_covariance.model_dump(),
            "initial_twist_with_covariance": kin.twist_with_covariance.model_dump(),
            "initial_acceleration_with_covariance": (
                accel.model_dump() if accel is not None else _zero_accel()
            ),
            "predicted_paths": [_path(obj, p) for p in paths],
        },
        "shape": obj.shape.model_dump(),
    }


def _zero_accel() -> dict[str, Any]:
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {"accel": {"linear": zero, "angular": dict(zero)}, "covariance": [0.0] * 36}


def _path(obj: TrackedObject, path: dict[str, Any]) -> dict[str, Any]:
    """A PredictedPath: the object's pose now, then one pose per point of the (F, 6)
    table, at the path's own height and with the yaw of its direction of motion."""
    pose = obj.kinematics.pose_with_covariance.pose
    table: np.ndarray = path["path"]
    q = pose.orientation
    start = np.array([[pose.position.x, pose.position.y]])
    xy = np.concatenate([start, table[:, 1:3]])
    yaw = path_yaw_rad(xy, yaw_from_quaternion(q.x, q.y, q.z, q.w))
    quats = quaternion_from_yaw(yaw[1:]).tolist()
    z = pose.position.z
    poses = [pose.model_dump()] + [
        {"position": {"x": p[0], "y": p[1], "z": z},
         "orientation": {"x": r[0], "y": r[1], "z": r[2], "w": r[3]}}
        for p, r in zip(xy[1:].tolist(), quats, strict=True)
    ]  # fmt: skip
    return {
        "path": poses,
        "time_step": duration_from_seconds(path["time_step"]),
        "confidence": path["confidence"],
    }


def _extras(predicted: dict[str, Any] | None) -> dict[str, Any]:
    if predicted is None:
        return {"source": None, "maneuver_probabilities": None, "flags": None}
    return {
        "source": predicted["source"],
        "maneuver_probabilities": predicted["maneuver_probabilities"],
        "flags": predicted["flags"],
    }
