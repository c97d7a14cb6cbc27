"""Autoware's ``autoware_perception_msgs`` TrackedObjects / PredictedObjects for rosbags.

A bag whose connections embed their message definitions (MCAP, rosbag2 from Iron on) is
decoded with those; these definitions serve bags without them (Humble's ``.db3``) and
the MCAP files ``citf replay --record`` writes. :func:`make` builds any message of the
store with every field not given at its zero value, so a writer names only what it sets.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

PKG = "autoware_perception_msgs/msg"
TRACKED_OBJECTS = f"{PKG}/TrackedObjects"
PREDICTED_OBJECTS = f"{PKG}/PredictedObjects"
# The same message in Autoware.Auto's package name (older bags): read alike, by field name.
TRACKED_TYPES = (TRACKED_OBJECTS, "autoware_auto_perception_msgs/msg/TrackedObjects")

_CLASSIFICATION = """\
uint8 UNKNOWN = 0
uint8 CAR = 1
uint8 TRUCK = 2
uint8 BUS = 3
uint8 TRAILER = 4
uint8 MOTORCYCLE = 5
uint8 BICYCLE = 6
uint8 PEDESTRIAN = 7
uint8 label
float32 probability
"""
_SHAPE = """\
uint8 BOUNDING_BOX = 0
uint8 CYLINDER = 1
uint8 POLYGON = 2
uint8 type
geometry_msgs/Polygon footprint
geometry_msgs/Vector3 dimensions
"""
_TRACKED_KINEMATICS = """\
uint8 UNAVAILABLE = 0
uint8 SIGN_UNKNOWN = 1
uint8 AVAILABLE = 2
geometry_msgs/PoseWithCovariance pose_with_covariance
uint8 orientation_availability
geometry_msgs/TwistWithCovariance twist_with_covariance
geometry_msgs/AccelWithCovariance acceleration_with_covariance
bool is_stationary
"""
_OBJECT = """\
unique_identifier_msgs/UUID object_id
float32 existence_probability
ObjectClassification[] classification
{kinematics} kinematics
Shape shape
"""
_PREDICTED_KINEMATICS = """\
geometry_msgs/PoseWithCovariance initial_pose_with_covariance
geometry_msgs/TwistWithCovariance initial_twist_with_covariance
geometry_msgs/AccelWithCovariance initial_acceleration_with_covariance
PredictedPath[] predicted_paths
"""
_PREDICTED_PATH = """\
geometry_msgs/Pose[<=100] path
builtin_interfaces/Duration time_step
float32 confidence
"""
DEFINITIONS = {
    "ObjectClassification": _CLASSIFICATION,
    "Shape": _SHAPE,
    "TrackedObjectKinematics": _TRACKED_KINEMATICS,
    "TrackedObject": _OBJECT.format(kinematics="TrackedObjectKinematics"),
    "TrackedObjects": "std_msgs/Header header\nTrackedObject[] objects\n",
    "PredictedPath": _PREDICTED_PATH,
    "PredictedObjectKinematics": _PREDICTED_KINEMATICS,
    "PredictedObject": _OBJECT.format(kinematics="PredictedObjectKinematics"),
    "PredictedObjects": "std_msgs/Header header\nPredictedObject[] objects\n",
}


_NUMPY = {"byte": "uint8", "char": "uint8"}  # ROS primitive names numpy does not know


@functools.cache
def typestore() -> Any:
    """ROS 2 Humble's standard messages and the Autoware ones above (a rosbags Typestore)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in DEFINITIONS.items():
        types.update(get_types_from_msg(text, f"{PKG}/{name}"))
    store.register(types)
    return store


def make(typename: str, **fields: Any) -> Any:
    """A message of ``typename``: ``fields`` as given, every other at its zero value."""
    store = typestore()
    _consts, defs = store.fielddefs[typename]
    values = {name: fields[name] if name in fields else _zero(desc) for name, desc in defs}
    return store.types[typename](**values)


def _zero(desc: tuple[Any, Any]) -> Any:
    from rosbags.interfaces import Nodetype

    kind, arg = desc
    if kind == Nodetype.BASE:
        return "" if arg[0] == "string" else False if arg[0] == "bool" else 0
    if kind == Nodetype.NAME:
        return make(arg)
    inner, length = arg
    numeric = inner[0] == Nodetype.BASE and inner[1][0] != "string"
    if kind == Nodetype.ARRAY:  # fixed length
        if numeric:
            return np.zeros(length, dtype=_NUMPY.get(inner[1][0], inner[1][0]))
        return [_zero(inner) for _ in range(length)]
    return np.zeros(0, dtype=_NUMPY.get(inner[1][0], inner[1][0])) if numeric else []


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """Rotation about z (rad, counter-clockwise from +x) of a unit quaternion."""
    return float(np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))


def quaternion_of(yaw_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation by ``yaw_rad`` about z."""
    return 0.0, 0.0, float(np.sin(yaw_rad / 2.0)), float(np.cos(yaw_rad / 2.0))
