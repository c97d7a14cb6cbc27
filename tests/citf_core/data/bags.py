"""Small ROS 2 bags of Autoware TrackedObjects, written by rosbags' own rosbag2 writer."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from citf_core.data.autoware_msgs import TRACKED_OBJECTS, make, quaternion_of, typestore

STAMP0_NS = 1_700_000_000 * 10**9  # a wall-clock stamp, as a real recording has


@dataclass(frozen=True)
class Car:
    """A car driving straight at ``speed_mps`` along ``yaw_rad`` from (x0, y0)."""

    uuid: bytes
    x0_m: float
    y0_m: float
    yaw_rad: float
    speed_mps: float
    length_m: float = 4.5
    width_m: float = 1.8

    def at(self, t_s: float) -> tuple[float, float]:
        d = self.speed_mps * t_s
        return self.x0_m + d * math.cos(self.yaw_rad), self.y0_m + d * math.sin(self.yaw_rad)


CARS = (
    Car(bytes(range(16)), 0.0, 0.0, 0.0, 20.0),
    Car(bytes(range(16, 32)), 10.0, 3.7, 0.0, 25.0),
    Car(bytes(range(32, 48)), 50.0, -20.0, math.pi / 2, 10.0),  # northbound
)


def tracked_object(car: Car, t_s: float, label: int = 1) -> Any:
    x, y = car.at(t_s)
    qx, qy, qz, qw = quaternion_of(car.yaw_rad)
    pose = make(
        "geometry_msgs/msg/Pose",
        position=make("geometry_msgs/msg/Point", x=x, y=y),
        orientation=make("geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw),
    )
    body = make("geometry_msgs/msg/Vector3", x=car.speed_mps)  # forward, in the body frame
    kinematics = make(
        "autoware_perception_msgs/msg/TrackedObjectKinematics",
        pose_with_covariance=make("geometry_msgs/msg/PoseWithCovariance", pose=pose),
        orientation_availability=2,
        twist_with_covariance=make("geometry_msgs/msg/TwistWithCovariance",
                                   twist=make("geometry_msgs/msg/Twist", linear=body)),
    )  # fmt: skip
    classes = [make("autoware_perception_msgs/msg/ObjectClassification", label=0, probability=0.2),
               make("autoware_perception_msgs/msg/ObjectClassification", label=label,
                    probability=0.8)]  # fmt: skip
    dims = make("geometry_msgs/msg/Vector3", x=car.length_m, y=car.width_m, z=1.5)
    return make(
        "autoware_perception_msgs/msg/TrackedObject",
        object_id=make(
            "unique_identifier_msgs/msg/UUID", uuid=np.frombuffer(car.uuid, np.uint8).copy()
        ),
        existence_probability=0.9,
        classification=classes,
        kinematics=kinematics,
        shape=make("autoware_perception_msgs/msg/Shape", type=0, dimensions=dims),
    )


def tracked_objects(t_s: float, objects: Sequence[Any]) -> Any:
    sec, nanosec = divmod(STAMP0_NS + round(t_s * 1e9), 10**9)
    stamp = make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
    header = make("std_msgs/msg/Header", stamp=stamp, frame_id="map")
    return make(TRACKED_OBJECTS, header=header, objects=list(objects))


def write_bag(
    out: Path,
    seconds: float = 4.0,
    rate_hz: float = 10.0,
    cars: Sequence[Car] = CARS,
    storage: StoragePlugin = StoragePlugin.MCAP,
    topic: str = "/perception/object_recognition/tracking/objects",
    extra: Sequence[tuple[str, str, Any]] = (),
) -> Path:
    """A rosbag2 directory with one TrackedObjects message per 1/rate_hz s, every car in
    each, and ``extra`` (topic, type, message) once at the start. Returns ``out``."""
    store = typestore()
    with Writer(out, version=8, storage_plugin=storage) as writer:
        conn = writer.add_connection(topic, TRACKED_OBJECTS, typestore=store)
        for name, msgtype, msg in extra:
            other = writer.add_connection(name, msgtype, typestore=store)
            writer.write(other, STAMP0_NS, bytes(store.serialize_cdr(msg, msgtype)))
        for k in range(round(seconds * rate_hz) + 1):
            t = k / rate_hz
            msg = tracked_objects(t, [tracked_object(c, t) for c in cars])
            data = bytes(store.serialize_cdr(msg, TRACKED_OBJECTS))
            writer.write(conn, STAMP0_NS + round(t * 1e9), data)
    return out


def mcap_file(bag_dir: Path) -> Path:
    """The one ``.mcap`` file of a rosbag2 directory of MCAP storage."""
    (path,) = bag_dir.glob("*.mcap")
    return path
