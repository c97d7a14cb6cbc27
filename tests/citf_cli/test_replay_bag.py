"""``citf replay`` of a ROS 2 bag, ``--record out.mcap``, read back with the mcap reader and
decoded from the file's own schemas by mcap-ros2-support (Foxglove's decoder, not ours)."""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from citf_cli.main import main
from tests.citf_core.data.bags import CARS, STAMP0_NS, mcap_file, write_bag
from tests.ops.servers import Replica, start_replica, stop, wait_ready
from tests.service.conftest import model_dir

__all__ = ["model_dir"]


@pytest.fixture(scope="module")
def server(model_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Replica]:
    replica = start_replica(model_dir, "r1", tmp_path_factory.mktemp("bag") / "serve.log")
    try:
        wait_ready(replica)
        yield replica
    finally:
        stop(replica.proc)


def read_back(path: Path) -> dict[str, list[tuple[int, Any, str]]]:
    """topic -> [(log time ns, decoded message, schema encoding)] of an MCAP file, each
    channel decoded from its embedded schema."""
    ros2 = DecoderFactory()
    out: dict[str, list[tuple[int, Any, str]]] = {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            assert schema is not None
            decoder = ros2.decoder_for(channel.message_encoding, schema)
            assert decoder is not None, channel.topic
            decoded = decoder(message.data)
            out.setdefault(channel.topic, []).append((message.log_time, decoded, schema.encoding))
    return out


def test_a_bag_replays_and_the_record_opens_with_the_mcap_reader(
    server: Replica, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path / "bag", seconds=4.0)
    out = tmp_path / "out.mcap"
    argv = ["replay", str(mcap_file(bag)), "--url", server.url, "--rate", "5", "--speed", "4",
            "--record", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "requests 21, ok 21" in printed and f"to {out}" in printed
    topics = read_back(out)
    assert set(topics) == {"/citf/tracked_objects", "/citf/predicted_objects", "/citf/markers",
                           "/citf/answers"}  # fmt: skip
    assert {len(v) for v in topics.values()} == {21}
    stamps = [t for t, _m, _e in topics["/citf/tracked_objects"]]
    assert stamps[0] == STAMP0_NS and stamps[-1] == STAMP0_NS + 4 * 10**9  # the bag's times
    assert {e for v in topics.values() for _t, _m, e in v} == {"ros2msg"}

    last_scene = topics["/citf/tracked_objects"][-1][1]
    assert last_scene.header.frame_id == "map"
    assert {bytes(o.object_id.uuid) for o in last_scene.objects} == {c.uuid for c in CARS}
    north = next(o for o in last_scene.objects if bytes(o.object_id.uuid) == CARS[2].uuid)
    assert north.kinematics.twist_with_covariance.twist.linear.x == pytest.approx(10.0)
    assert abs(north.kinematics.twist_with_covariance.twist.linear.y) < 1e-9  # body frame

    _t, predicted, _e = topics["/citf/predicted_objects"][-1]
    assert {bytes(o.object_id.uuid) for o in predicted.objects} == {c.uuid for c in CARS}
    paths = predicted.objects[0].kinematics.predicted_paths
    assert len(paths) == 9 and math.isclose(sum(p.confidence for p in paths), 1.0, rel_tol=1e-4)
    assert {len(p.path) for p in paths} == {25}
    assert {(p.time_step.sec, p.time_step.nanosec) for p in paths} == {(0, 200_000_000)}

    markers = topics["/citf/markers"][-1][1].markers
    kinds = Counter((m.ns, m.type) for m in markers)
    assert kinds[("vehicles", 1)] == 3 and kinds[("paths", 4)] == 27
    answer = json.loads(topics["/citf/answers"][-1][1].data)
    assert {o["object_id"] for o in answer["objects"]} == {1, 2, 3}


def test_the_record_replays_again(server: Replica, tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", seconds=1.0)
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    base = ["--url", server.url, "--speed", "8", "--no-progress"]
    assert main(["replay", str(bag), *base, "--record", str(first)]) == 0
    # The record holds tracked objects on one topic: it is a bag citf replay reads.
    assert main(["replay", str(first), *base, "--record", str(second)]) == 0
    scenes = read_back(second)["/citf/tracked_objects"]
    assert len(scenes) == 11 and scenes[0][0] == STAMP0_NS


def test_bag_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / "bag", seconds=1.0)
    empty = write_bag(tmp_path / "empty", cars=[], topic="/nothing")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n garbage")
    url = ["--url", "http://127.0.0.1:9", "--no-progress"]
    for argv, message in [
        ([str(empty), *url], "no object in any"),
        ([str(bag), *url, "--topic", "/nope"], "no autoware_perception_msgs/msg/TrackedObjects"),
        ([str(junk), *url], "not a readable"),
        ([str(bag), *url, "--record", str(tmp_path / "o.mcap"), "--sessions", "2"], "one session"),
        ([str(bag), *url, "--record", str(tmp_path / "no" / "o.mcap")], "cannot write"),
    ]:
        assert main(["replay", *argv]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and message in err and "Traceback" not in err, err
