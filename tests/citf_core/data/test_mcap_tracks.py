"""Reading Autoware TrackedObjects from bags: MCAP and sqlite3 storage, bare .mcap files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin

from citf_core.data.autoware_msgs import quaternion_of, yaw_of
from citf_core.data.mcap_tracks import read_tracked_objects
from tests.citf_core.data.bags import CARS, STAMP0_NS, mcap_file, tracked_object, write_bag


@pytest.mark.parametrize("form", ["mcap-dir", "mcap-file", "sqlite3-dir"])
def test_rows_carry_uuid_pose_world_velocity_size_and_class(tmp_path: Path, form: str) -> None:
    storage = StoragePlugin.SQLITE3 if form.startswith("sqlite3") else StoragePlugin.MCAP
    bag = write_bag(tmp_path / "bag", seconds=1.0, storage=storage)
    rows = read_tracked_objects(mcap_file(bag) if form == "mcap-file" else bag)
    assert rows.topic == "/perception/object_recognition/tracking/objects"
    assert rows.frame_id == "map" and rows.stamp0_ns == STAMP0_NS
    assert len(rows.t_s) == 11 * len(CARS)
    assert rows.t_s[0] == 0.0 and rows.t_s[-1] == pytest.approx(1.0)
    north = rows.uuid == CARS[2].uuid.hex()
    assert north.sum() == 11
    cols = {k: v[north] for k, v in rows.columns.items()}
    # 10 m/s forward in the body frame of a car facing +y is +y in the world frame.
    np.testing.assert_allclose(cols["vx"], 0.0, atol=1e-12)
    np.testing.assert_allclose(cols["vy"], 10.0)
    np.testing.assert_allclose(cols["heading"], math.pi / 2)
    np.testing.assert_allclose(cols["y"], -20.0 + 10.0 * rows.t_s[north])
    assert set(cols["length"]) == {4.5} and set(cols["width"]) == {1.8}
    assert set(rows.label) == {1}  # the most probable class, not the first


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi])
def test_yaw_and_quaternion_are_inverse(yaw: float) -> None:
    back = yaw_of(*quaternion_of(yaw))
    assert math.isclose(math.cos(back), math.cos(yaw), abs_tol=1e-12)
    assert math.isclose(math.sin(back), math.sin(yaw), abs_tol=1e-12)


def test_a_bag_without_tracked_objects_names_its_topics(tmp_path: Path) -> None:
    hello = ("/chatter", "std_msgs/msg/String", _string("hello"))
    bag = write_bag(tmp_path / "bag", cars=[], extra=[hello], topic="/other")
    with pytest.raises(ValueError, match="no object in any"):
        read_tracked_objects(bag)
    with pytest.raises(ValueError, match=r"no autoware_perception_msgs/msg/TrackedObjects .*"
                       r"/chatter \(std_msgs/msg/String\)"):  # fmt: skip
        read_tracked_objects(bag, topic="/chatter")


def test_two_topics_need_a_choice(tmp_path: Path) -> None:
    from tests.citf_core.data.bags import tracked_objects

    second = ("/second", "autoware_perception_msgs/msg/TrackedObjects", tracked_objects(0.0, []))
    bag = write_bag(tmp_path / "bag", seconds=0.5, extra=[second])
    with pytest.raises(ValueError, match="choose one"):
        read_tracked_objects(bag)
    rows = read_tracked_objects(bag, topic="/perception/object_recognition/tracking/objects")
    assert len(rows.t_s) == 6 * len(CARS)


def test_an_object_twice_in_one_message_is_refused(tmp_path: Path) -> None:
    from tests.citf_core.data.bags import tracked_objects

    twice = tracked_objects(0.0, [tracked_object(CARS[0], 0.0), tracked_object(CARS[0], 0.0)])
    bag = write_bag(tmp_path / "bag", seconds=0.0, cars=[], extra=[(
        "/dup", "autoware_perception_msgs/msg/TrackedObjects", twice)], topic="/empty")  # fmt: skip
    with pytest.raises(ValueError, match="twice"):
        read_tracked_objects(bag, topic="/dup")


def test_a_file_that_is_not_a_bag_is_a_value_error(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError, match="not a readable"):
        read_tracked_objects(junk)


def _string(text: str) -> object:
    from citf_core.data.autoware_msgs import make

    return make("std_msgs/msg/String", data=text)
