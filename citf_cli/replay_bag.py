"""``citf replay`` and ROS 2 bags: a bag of TrackedObjects in, an MCAP file of the replay out.

In: :func:`citf_core.data.mcap_tracks.read_tracked_objects`, its UUIDs numbered 1, 2, ...
(the ids the service sees; the online accuracy scores integer ids) and kept to write back.

Out (``--record out.mcap``), every channel with its schema embedded, all stamped with the
bag's own times:

- ``/citf/tracked_objects`` (``autoware_perception_msgs/msg/TrackedObjects``): each scene
  as sent; ``/citf/predicted_objects`` (``.../PredictedObjects``): each answer, a
  ``PredictedPath`` per mode (poses with the yaw of the path, ``time_step``, confidence);
- ``/citf/markers`` (``visualization_msgs/msg/MarkerArray``): boxes and predicted paths
  (alpha = confidence; green the model's, orange kinematic), which Foxglove's 3D panel
  draws as they are;
- ``/citf/answers`` (``std_msgs/msg/String``, the JSON text): the service's answers
  whole (sigmas, maneuver probabilities, source), which Autoware's messages have no
  field for.

Every channel is ``ros2msg``/CDR, the encoding of ROS 2's own MCAP files: Foxglove
decodes them from the embedded definitions without ROS, ROS 2 tools replay them, and
``citf replay`` (rosbags) reads the file back, which a JSON channel would stop.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from citf_client import Answer
from citf_core.data.autoware_msgs import PREDICTED_OBJECTS, TRACKED_OBJECTS, make, quaternion_of
from citf_core.data.autoware_msgs import typestore as autoware_typestore
from service.client.recording import Recording, Scene
from service.client.replay import SessionPlan

BAG_SUFFIXES = (".mcap", ".db3")
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
STRING = "std_msgs/msg/String"
TOPICS = {
    TRACKED_OBJECTS: "/citf/tracked_objects",
    PREDICTED_OBJECTS: "/citf/predicted_objects",
    MARKER_ARRAY: "/citf/markers",
    STRING: "/citf/answers",
}
_CUBE, _LINE_STRIP, _DELETE_ALL = 1, 4, 3  # visualization_msgs/Marker type / action


def is_bag(path: Path) -> bool:
    """A ``.mcap`` / ``.db3`` file or a rosbag2 directory (``metadata.yaml``)."""
    return path.suffix in BAG_SUFFIXES or (path / "metadata.yaml").is_file()


def bag_recording(path: Path, topic: str | None) -> tuple[Recording, dict[int, bytes], Any]:
    """The bag as one :class:`Recording`, the UUID of each of its ids, and its rows."""
    from citf_core.data.mcap_tracks import read_tracked_objects

    rows = read_tracked_objects(path, topic)
    uuids, index = np.unique(rows.uuid, return_inverse=True)
    ids = index.astype(np.int64) + 1
    recording = Recording(path.stem, rows.t_s, ids, rows.columns)
    return recording, {i + 1: bytes.fromhex(u) for i, u in enumerate(uuids)}, rows


def uuid_of(vehicle_id: int) -> bytes:
    """A track id's 16-byte UUID where the source had none (the id, big-endian)."""
    return int(vehicle_id).to_bytes(16, "big", signed=True)


class McapRecorder:
    """Writes each replayed snapshot and its answer (``on_answer``) to one MCAP file."""

    def __init__(
        self, path: Path, uuids: Mapping[int, bytes] | None = None, frame_id: str = "map",
        stamp0_ns: int = 0,
    ) -> None:  # fmt: skip
        from mcap.writer import Writer

        self.uuids, self.frame_id, self.stamp0_ns = dict(uuids or {}), frame_id, stamp0_ns
        self.store = autoware_typestore()
        self.file = path.open("wb")
        self.writer = Writer(self.file)
        self.writer.start(profile="ros2", library="citf replay")
        self.channels = {name: self._ros_channel(name, topic) for name, topic in TOPICS.items()}
        self.messages = 0

    def _ros_channel(self, typename: str, topic: str) -> int:
        text, _md5 = self.store.generate_msgdef(typename, ros_version=2)
        schema = self.writer.register_schema(typename, "ros2msg", text.encode())
        return int(self.writer.register_channel(topic, "cdr", schema))

    def on_answer(self, plan: SessionPlan, scene: Scene, answer: Answer) -> None:
        """Record the scene as sent and, when it was answered, the predictions."""
        stamp = self.stamp0_ns + round(scene.t_s * 1e9)
        vehicles = {v["id"]: v for v in plan.recording.vehicles(scene)}
        header = self._header(stamp)
        tracked = [self._tracked(v) for v in vehicles.values()]
        self._write(TRACKED_OBJECTS, stamp, make(TRACKED_OBJECTS, header=header, objects=tracked))
        if answer.status != 200 or answer.body is None:
            return
        objects = [o for o in answer.body.get("objects", []) if o.get("object_id") in vehicles]
        predicted = [self._predicted(o, vehicles[o["object_id"]]) for o in objects]
        msg = make(PREDICTED_OBJECTS, header=header, objects=predicted)
        self._write(PREDICTED_OBJECTS, stamp, msg)
        markers = make(MARKER_ARRAY, markers=self._markers(header, vehicles, objects))
        self._write(MARKER_ARRAY, stamp, markers)
        self._write(STRING, stamp, make(STRING, data=json.dumps(answer.body)))

    def close(self) -> None:
        self.writer.finish()
        self.file.close()

    def _write(self, typename: str, stamp_ns: int, msg: Any) -> None:
        data = bytes(self.store.serialize_cdr(msg, typename))
        self.writer.add_message(self.channels[typename], stamp_ns, data, stamp_ns)
        self.messages += 1

    def _header(self, stamp_ns: int) -> Any:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        time = make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
        return make("std_msgs/msg/Header", stamp=time, frame_id=self.frame_id)

    def _uuid(self, vehicle_id: int) -> Any:
        raw = self.uuids.get(vehicle_id) or uuid_of(vehicle_id)
        return make("unique_identifier_msgs/msg/UUID", uuid=np.frombuffer(raw, np.uint8).copy())

    def _tracked(self, v: dict[str, Any]) -> Any:
        yaw = float(v.get("heading", 0.0))
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy = float(v.get("vx", 0.0)), float(v.get("vy", 0.0))
        body_vx, body_vy = c * vx + s * vy, -s * vx + c * vy  # world -> body frame
        twist = make("geometry_msgs/msg/Twist", linear=_vector(body_vx, body_vy))
        kinematics = make(
            "autoware_perception_msgs/msg/TrackedObjectKinematics",
            pose_with_covariance=make("geometry_msgs/msg/PoseWithCovariance", pose=_pose(v, yaw)),
            orientation_availability=2,
            twist_with_covariance=make("geometry_msgs/msg/TwistWithCovariance", twist=twist),
        )
        return make("autoware_perception_msgs/msg/TrackedObject", object_id=self._uuid(v["id"]),
                    existence_probability=1.0, classification=[_car()], kinematics=kinematics,
                    shape=_shape(v))  # fmt: skip

    def _predicted(self, obj: dict[str, Any], v: dict[str, Any]) -> Any:
        yaw = float(v.get("heading", 0.0))
        paths = [_path(p, (v["x"], v["y"])) for p in obj.get("predicted_paths", [])]
        kinematics = make(
            "autoware_perception_msgs/msg/PredictedObjectKinematics",
            initial_pose_with_covariance=make(
                "geometry_msgs/msg/PoseWithCovariance", pose=_pose(v, yaw)
            ),
            predicted_paths=paths,
        )
        return make("autoware_perception_msgs/msg/PredictedObject", object_id=self._uuid(v["id"]),
                    existence_probability=1.0, classification=[_car()], kinematics=kinematics,
                    shape=_shape(v))  # fmt: skip

    def _markers(self, header: Any, vehicles: dict[Any, dict], objects: list[dict]) -> list[Any]:
        out = [make("visualization_msgs/msg/Marker", header=header, action=_DELETE_ALL)]
        for vid, v in vehicles.items():
            size = make("geometry_msgs/msg/Vector3", x=v.get("length", 4.5),
                        y=v.get("width", 1.8), z=1.5)  # fmt: skip
            out.append(make("visualization_msgs/msg/Marker", header=header, ns="vehicles",
                            id=int(vid), type=_CUBE, pose=_pose(v, float(v.get("heading", 0.0))),
                            scale=size, color=_color(0.4, 0.6, 0.9, 0.8)))  # fmt: skip
        for obj in objects:
            rgb = (0.2, 0.8, 0.3) if obj.get("source", "model") == "model" else (1.0, 0.6, 0.1)
            for k, p in enumerate(obj.get("predicted_paths", [])):
                points = [_point(q["x"], q["y"]) for q in p["path"]]
                out.append(make("visualization_msgs/msg/Marker", header=header, ns="paths",
                                id=int(obj["object_id"]) * 64 + k, type=_LINE_STRIP,
                                scale=make("geometry_msgs/msg/Vector3", x=0.3), points=points,
                                color=_color(*rgb, max(0.15, float(p["confidence"])))))  # fmt: skip
        return out


def _vector(x: float, y: float) -> Any:
    return make("geometry_msgs/msg/Vector3", x=float(x), y=float(y))


def _point(x: float, y: float) -> Any:
    return make("geometry_msgs/msg/Point", x=float(x), y=float(y))


def _orientation(yaw: float) -> Any:
    qx, qy, qz, qw = quaternion_of(yaw)
    return make("geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw)


def _pose(v: Mapping[str, Any], yaw: float) -> Any:
    return make("geometry_msgs/msg/Pose", position=_point(v["x"], v["y"]),
                orientation=_orientation(yaw))  # fmt: skip


def _color(r: float, g: float, b: float, a: float) -> Any:
    return make("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=a)


def _car() -> Any:
    return make("autoware_perception_msgs/msg/ObjectClassification", label=1, probability=1.0)


def _shape(v: Mapping[str, Any]) -> Any:
    dims = make("geometry_msgs/msg/Vector3", x=float(v.get("length", 0.0)),
                y=float(v.get("width", 0.0)))  # fmt: skip
    return make("autoware_perception_msgs/msg/Shape", type=0, dimensions=dims)


def _path(path: Mapping[str, Any], start_xy: tuple[float, float]) -> Any:
    """One mode as a PredictedPath: each pose faces from the point before it."""
    poses, (px, py) = [], start_xy
    for q in path["path"]:
        yaw = math.atan2(q["y"] - py, q["x"] - px)
        poses.append(make("geometry_msgs/msg/Pose", position=_point(q["x"], q["y"]),
                          orientation=_orientation(yaw)))  # fmt: skip
        px, py = q["x"], q["y"]
    sec, nanosec = divmod(round(float(path.get("time_step", 0.2)) * 1e9), 1_000_000_000)
    step = make("builtin_interfaces/msg/Duration", sec=sec, nanosec=nanosec)
    return make("autoware_perception_msgs/msg/PredictedPath", path=poses, time_step=step,
                confidence=float(path["confidence"]))  # fmt: skip
