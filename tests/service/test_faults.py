"""Per-vehicle faults stay per vehicle: a teleport (with and without vx, vy), an id swap
or a reused id restarts the tracks concerned, flagged, and the other vehicles of the
snapshot are answered as if the faulty one had been another vehicle."""

from __future__ import annotations

import copy
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.service.conftest import stream_bodies

JUMP_AT = 32  # t = 3.2 s, a grid tick with every vehicle ready


def _post(client: TestClient, body: dict[str, Any]) -> dict[str, Any]:
    r = client.post("/v1/predict", json=body)
    assert r.status_code == 200, r.text
    return r.json()


def _model_objects(answer: dict[str, Any]) -> dict[object, dict[str, Any]]:
    """The objects the model predicted (not a kinematic first-frame answer)."""
    return {o["object_id"]: o for o in answer["objects"] if o.get("source") != "kinematic"}


def _assert_restarted(answer: dict[str, Any], vid: int) -> None:
    """Not predicted from a history across the fault: pending, or answered kinematically
    with the restart flagged and no maneuver probabilities."""
    assert vid not in _model_objects(answer)
    for o in answer["objects"]:
        if o["object_id"] == vid:
            assert o["flags"]["track_restarted"] is True
            assert o["maneuver_probabilities"] is None
            return
    assert vid in answer["pending"]


def _stream(session_id: str, velocity_sent: bool) -> list[dict[str, Any]]:
    bodies = stream_bodies(session_id, seconds=3.4)
    if not velocity_sent:
        for body in bodies:
            for v in body["vehicles"]:
                if v["id"] == 2:
                    del v["vx"], v["vy"]
    return bodies


def _vehicle(body: dict[str, Any], vid: int) -> dict[str, Any]:
    return next(v for v in body["vehicles"] if v["id"] == vid)


def _unflagged(answer: dict[str, Any], ids: list[int]) -> None:
    objects = _model_objects(answer)
    assert sorted(objects) == ids  # type: ignore[type-var]
    for o in objects.values():
        assert o["flags"] == {"interpolated": False, "track_restarted": False}


@pytest.mark.parametrize("velocity_sent", [True, False])
def test_a_teleport_restarts_one_vehicle_and_answers_the_others(
    client: TestClient, velocity_sent: bool
) -> None:
    bodies = _stream("jump", velocity_sent)
    for body in bodies[:JUMP_AT]:
        _post(client, body)
    _vehicle(bodies[JUMP_AT], 2)["x"] += 10_000.0  # a 422 for 9 snapshots without vx before
    answers = [_post(client, body) for body in bodies[JUMP_AT:]]
    _assert_restarted(answers[0], 2)
    for answer in answers:
        _unflagged(answer, [0, 1, 3, 4])

    # the same snapshot with vehicle 2 gone and, with a velocity, a newcomer where it jumped
    alike = copy.deepcopy(_stream("alike", velocity_sent))
    for body in alike[:JUMP_AT]:
        _post(client, body)
    jumped = _vehicle(bodies[JUMP_AT], 2)
    alike[JUMP_AT]["vehicles"] = [v for v in alike[JUMP_AT]["vehicles"] if v["id"] != 2]
    if velocity_sent:
        alike[JUMP_AT]["vehicles"].append(dict(jumped, id=99))
    want = _model_objects(_post(client, alike[JUMP_AT]))
    got = _model_objects(answers[0])
    assert got == {vid: want[vid] for vid in got}


def test_an_id_swap_restarts_both_and_no_other(client: TestClient) -> None:
    bodies = stream_bodies("swap", seconds=3.4)
    for body in bodies[:JUMP_AT]:
        _post(client, body)
    for body in bodies[JUMP_AT:]:  # 1 and 2: neighbouring lanes, 11 m apart
        a, b = _vehicle(body, 1), _vehicle(body, 2)
        a["id"], b["id"] = 2, 1
    answers = [_post(client, body) for body in bodies[JUMP_AT:]]
    _assert_restarted(answers[0], 1)
    _assert_restarted(answers[0], 2)
    for answer in answers:
        _unflagged(answer, [0, 3, 4])


def test_a_reused_id_restarts_its_track(client: TestClient) -> None:
    bodies = stream_bodies("reuse", seconds=3.4)
    for f, body in enumerate(bodies):
        if 20 <= f < 26:  # vehicle 4 gone for 0.6 s (within the maximum gap)
            body["vehicles"] = [v for v in body["vehicles"] if v["id"] != 4]
        elif f >= 26:  # and a new vehicle under its id, 300 m ahead
            _vehicle(body, 4)["x"] += 300.0
    answers = [_post(client, body) for body in bodies]
    _assert_restarted(answers[26], 4)  # was interpolated across 300 m before
    for answer in answers[30:]:
        assert 4 not in _model_objects(answer)
        _unflagged(answer, [0, 1, 2, 3])


def test_a_teleport_in_a_scene_model_session(scene_client: TestClient) -> None:
    bodies = stream_bodies("scene-jump", seconds=3.4)
    for body in bodies[:JUMP_AT]:
        _post(scene_client, body)
    _vehicle(bodies[JUMP_AT], 0)["y"] += 7.0  # two lanes sideways in 0.1 s
    answer = _post(scene_client, bodies[JUMP_AT])
    _assert_restarted(answer, 0)
    _unflagged(answer, [1, 2, 3, 4])


def test_a_teleport_inside_a_sent_history_restarts_that_vehicle(client: TestClient) -> None:
    """The resume form: histories of positions only, one with a 10 km jump in them."""
    ts = [round(0.1 * f, 1) for f in range(35)]
    vehicles = []
    for i in range(3):
        history = [{"t": t, "x": 15.0 * i + 20.0 * t, "y": 3.5 * i} for t in ts[:-1]]
        if i == 1:
            for point in history[20:]:
                point["x"] += 10_000.0  # was a 422 for the whole request
        now = {"id": i, "x": 15.0 * i + 20.0 * ts[-1], "y": 3.5 * i, "history": history}
        now["x"] += 10_000.0 if i == 1 else 0.0
        vehicles.append(now)
    answer = _post(client, {"timestamp": ts[-1], "vehicles": vehicles})
    assert 1 not in _model_objects(answer)  # its track restarted 1.4 s ago, in the history
    mine = [o for o in answer["objects"] if o["object_id"] == 1]
    assert all(o["maneuver_probabilities"] is None for o in mine)
    _unflagged(answer, [0, 2])
