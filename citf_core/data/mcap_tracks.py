"""Tracked objects from a ROS 2 bag or MCAP file: Autoware's TrackedObjects as plain rows.

rosbags reads a bag directory (``metadata.yaml`` with ``.db3`` or ``.mcap`` storage) or a
bare ``.mcap`` / ``.db3`` file without ROS installed, decoding CDR with the definitions
the file embeds (else :mod:`citf_core.data.autoware_msgs`'). The world frame is the
messages' ``header.frame_id`` (``map`` in Autoware); the twist is in the object's body
frame (x forward, y left) and is rotated into it with the pose's yaw.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from citf_core.data.autoware_msgs import TRACKED_TYPES, typestore, yaw_of

NUMBER_FIELDS = ("x", "y", "vx", "vy", "heading", "length", "width")


@dataclass(frozen=True)
class TrackedRows:
    """One row (R,) per object per message, in stamp order.

    ``t_s`` is s after ``stamp0_ns`` (the first message's ``header.stamp``); ``uuid`` the
    object's 16-byte id as 32 hex characters; ``columns`` maps each of
    :data:`NUMBER_FIELDS` to (R,) float64: position (m), world-frame velocity (m/s), yaw
    (rad), box length and width (m, 0 when unknown). ``label`` is the most probable
    Autoware classification (0 unknown, 1 car, 2 truck, ...).
    """

    topic: str
    frame_id: str
    stamp0_ns: int
    t_s: np.ndarray
    uuid: np.ndarray
    label: np.ndarray
    columns: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        shapes = [self.uuid.shape, self.label.shape] + [
            np.shape(self.columns[k]) if k in self.columns else None for k in NUMBER_FIELDS
        ]
        if self.t_s.ndim != 1 or any(s != (n,) for s in shapes):
            raise ValueError(f"tracked rows: every array must be of shape ({n},)")


def read_tracked_objects(path: Path, topic: str | None = None) -> TrackedRows:
    """Every TrackedObjects message of ``path`` (on ``topic``, or the file's one topic of
    that type). ValueError names what is wrong: no such messages, several topics, an
    object twice in one message, two messages of one stamp."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            connections = _tracked_connections(reader, path, topic)
            messages = [
                (reader.deserialize(raw, c.msgtype), t_ns)
                for c, t_ns, raw in reader.messages(connections=connections)
            ]
    except (AnyReaderError, KeyError) as exc:
        raise ValueError(f"{path}: not a readable ROS 2 bag or MCAP file: {exc}") from exc
    return _rows(connections[0].topic, messages)


def _tracked_connections(reader: Any, path: Path, topic: str | None) -> list[Any]:
    conns = [c for c in reader.connections if c.msgtype in TRACKED_TYPES]
    topics = sorted({c.topic for c in conns})
    if topic is not None:
        conns = [c for c in conns if c.topic == topic]
    if not conns:
        seen = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections}))
        where = f"on topic {topic} " if topic is not None else ""
        raise ValueError(
            f"{path}: no {TRACKED_TYPES[0]} messages {where}(topics: {seen or 'none'})"
        )
    if topic is None and len(topics) > 1:
        raise ValueError(f"{path}: tracked objects on {', '.join(topics)}; choose one (--topic)")
    return conns


def _rows(topic: str, messages: list[tuple[Any, int]]) -> TrackedRows:
    stamped = sorted((_stamp_ns(m, t_ns), i) for i, (m, t_ns) in enumerate(messages))
    rows: list[tuple[int, str, int, tuple[float, ...]]] = []
    for k, (stamp, i) in enumerate(stamped):
        if k and stamp == stamped[k - 1][0]:
            raise ValueError(f"{topic}: two messages stamped {stamp} ns")
        seen: set[str] = set()
        for obj in messages[i][0].objects:
            uid = bytes(obj.object_id.uuid).hex()
            if uid in seen:
                raise ValueError(f"{topic}: object {uid} twice in the message stamped {stamp} ns")
            seen.add(uid)
            rows.append((stamp, uid, _label(obj), _numbers(obj)))
    if not rows:
        raise ValueError(f"{topic}: {len(messages)} TrackedObjects messages, no object in any")
    stamp0 = stamped[0][0]
    numbers = np.array([r[3] for r in rows], dtype=np.float64)
    return TrackedRows(
        topic=topic,
        frame_id=str(messages[stamped[0][1]][0].header.frame_id),
        stamp0_ns=stamp0,
        t_s=np.array([(r[0] - stamp0) * 1e-9 for r in rows]),
        uuid=np.array([r[1] for r in rows]),
        label=np.array([r[2] for r in rows], dtype=np.int64),
        columns={k: numbers[:, j] for j, k in enumerate(NUMBER_FIELDS)},
    )


def _stamp_ns(msg: Any, log_time_ns: int) -> int:
    """The header stamp; the log time where a recorder left the stamp zero."""
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return stamp if stamp > 0 else int(log_time_ns)


def _numbers(obj: Any) -> tuple[float, ...]:
    """x, y, vx, vy (world frame), yaw, length, width of one TrackedObject."""
    pose = obj.kinematics.pose_with_covariance.pose
    q = pose.orientation
    yaw = yaw_of(q.x, q.y, q.z, q.w)
    twist = obj.kinematics.twist_with_covariance.twist.linear
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = float(c * twist.x - s * twist.y), float(s * twist.x + c * twist.y)
    dims = obj.shape.dimensions
    length, width = max(float(dims.x), 0.0), max(float(dims.y), 0.0)
    return float(pose.position.x), float(pose.position.y), vx, vy, yaw, length, width


def _label(obj: Any) -> int:
    classes = list(obj.classification)
    return int(max(classes, key=lambda c: c.probability).label) if classes else 0
