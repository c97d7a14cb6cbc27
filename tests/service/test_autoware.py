"""/v1/predict/autoware: Autoware's TrackedObjects in, PredictedObjects out, every field."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from citf_core.model import ExportedModel
from service.api.autoware import AutowarePredictRequest
from service.autoware import (
    autoware_field,
    body_to_world,
    duration_from_seconds,
    path_yaw_rad,
    quaternion_from_yaw,
    stamp_to_seconds,
    to_predict_request,
    uuid_to_vehicle_id,
    vehicle_id_to_uuid,
    world_to_body,
    yaw_from_quaternion,
)
from tests.service.conftest import make_client
from tests.service.test_auth import KEY_A, KEY_B, bearer, entries

ROUTE = "/v1/predict/autoware"


def _quat(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def tracked(i: int, x: float, y: float, yaw: float, speed: float, **extra: Any) -> dict[str, Any]:
    """A TrackedObject with every field set to a value of its own."""
    cov = [0.01 * (k + 1) + i for k in range(36)]
    return {
        "object_id": {"uuid": [i] * 15 + [200 + i]},
        "existence_probability": 0.75,
        "classification": [{"label": 1, "probability": 0.7}, {"label": 2, "probability": 0.25}],
        "kinematics": {
            "pose_with_covariance": {
                "pose": {"position": {"x": x, "y": y, "z": 1.25}, "orientation": _quat(yaw)},
                "covariance": cov,
            },
            "twist_with_covariance": {
                "twist": {
                    "linear": {"x": speed, "y": 0.0, "z": 0.0},
                    "angular": {"x": 0.0, "y": 0.0, "z": 0.01},
                },
                "covariance": cov[::-1],
            },
            "acceleration_with_covariance": {
                "accel": {
                    "linear": {"x": 0.5, "y": 0.0, "z": 0.0},
                    "angular": {"x": 0.0, "y": 0.0, "z": 0.0},
                },
                "covariance": [0.5] * 36,
            },
            "orientation_availability": 2,
            "is_stationary": False,
        },
        "shape": {
            "type": 2,
            "footprint": {
                "points": [
                    {"x": 2.2, "y": 0.9, "z": 0.0},
                    {"x": -2.2, "y": 0.9, "z": 0.0},
                    {"x": -2.2, "y": -0.9, "z": 0.0},
                ]
            },
            "dimensions": {"x": 4.4, "y": 1.8, "z": 1.5},
        },
        **extra,
    }


def body(t_s: float, objects: list[dict[str, Any]], **options: Any) -> dict[str, Any]:
    sec = math.floor(t_s)
    stamp = {"sec": sec, "nanosec": round((t_s - sec) * 1e9)}
    return {"header": {"stamp": stamp, "frame_id": "map"}, "objects": objects, **options}


def scene(t_s: float) -> list[dict[str, Any]]:
    """Two objects: one along +x at 20 m/s, one heading +y (a body-frame twist) at 10 m/s."""
    return [tracked(1, 10.0 + 20.0 * t_s, 2.0, 0.0, 20.0),
            tracked(2, 50.0, 5.0 + 10.0 * t_s, math.pi / 2, 10.0)]  # fmt: skip


# ---- the conversions, one by one


@pytest.mark.parametrize("yaw", [0.0, 0.4, -1.2, math.pi / 2, 3.0, -3.0, math.pi])
def test_yaw_and_quaternion_round_trip(yaw: float) -> None:
    q = quaternion_from_yaw(np.array(yaw))
    assert np.isclose(np.linalg.norm(q), 1.0)
    back = yaw_from_quaternion(*q.tolist())
    assert math.isclose(math.remainder(back - yaw, 2 * math.pi), 0.0, abs_tol=1e-12)


def test_yaw_of_a_tilted_unnormalised_quaternion() -> None:
    yaw, pitch, roll = 0.7, 0.1, -0.05  # z-y-x Euler angles
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    q = (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)  # fmt: skip
    assert math.isclose(yaw_from_quaternion(*(3.0 * c for c in q)), yaw, abs_tol=1e-12)


@pytest.mark.parametrize(
    ("vec", "yaw", "world"),
    [((10.0, 0.0), math.pi / 2, (0.0, 10.0)), ((3.0, 4.0), 0.0, (3.0, 4.0)),
     ((0.0, 1.0), math.pi / 2, (-1.0, 0.0)), ((2.0, 1.0), math.pi, (-2.0, -1.0))],
)  # fmt: skip
def test_body_and_world_frames(vec: tuple, yaw: float, world: tuple) -> None:
    np.testing.assert_allclose(body_to_world(*vec, yaw), world, atol=1e-12)
    np.testing.assert_allclose(world_to_body(*world, yaw), vec, atol=1e-12)


def test_uuid_and_vehicle_id_round_trip() -> None:
    uuid = [0, 1, 2, 254, 255, *range(11)]
    vid = uuid_to_vehicle_id(uuid)
    assert vid == "000102feff000102030405060708090a" and vehicle_id_to_uuid(vid) == uuid
    with pytest.raises(ValueError, match="16 numbers"):
        uuid_to_vehicle_id([1, 2, 3])
    with pytest.raises(ValueError, match="32 hex"):
        vehicle_id_to_uuid("abcd")


@pytest.mark.parametrize(
    ("seconds", "duration"),
    [(0.2, {"sec": 0, "nanosec": 200_000_000}), (1.5, {"sec": 1, "nanosec": 500_000_000}),
     (-0.5, {"sec": -1, "nanosec": 500_000_000}), (3.0, {"sec": 3, "nanosec": 0})],
)  # fmt: skip
def test_durations_and_stamps(seconds: float, duration: dict) -> None:
    assert duration_from_seconds(seconds) == duration
    assert math.isclose(stamp_to_seconds(**duration), seconds)


def test_path_yaw_follows_the_motion_and_holds_when_standing() -> None:
    xy = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.0], [-1.0, 1.0]])
    np.testing.assert_allclose(path_yaw_rad(xy, 0.3), [0.3, math.pi / 2, math.pi / 2, math.pi])
    np.testing.assert_allclose(path_yaw_rad(np.zeros((3, 2)), -1.0), [-1.0, -1.0, -1.0])


@pytest.mark.parametrize(
    ("compact", "autoware"),
    [("timestamp", "header.stamp"), ("frame_id", "header.frame_id"),
     ("vehicles", "objects"), ("vehicles[3]", "objects[3]"),
     ("vehicles[3].id", "objects[3].object_id"),
     ("vehicles[0].x", "objects[0].kinematics.pose_with_covariance.pose.position.x"),
     ("vehicles[2].vy", "objects[2].kinematics.twist_with_covariance.twist.linear"),
     ("vehicles[1].ax", "objects[1].kinematics.acceleration_with_covariance.accel.linear"),
     ("vehicles[1].heading", "objects[1].kinematics.pose_with_covariance.pose.orientation"),
     ("vehicles[4].width", "objects[4].shape.dimensions.y"), ("max_paths", "max_paths"),
     ("session_id", "session_id")],
)  # fmt: skip
def test_compact_fields_are_named_as_autoware_fields(compact: str, autoware: str) -> None:
    assert autoware_field(compact) == autoware


def test_a_tracked_object_becomes_a_world_frame_vehicle() -> None:
    obj = tracked(3, 1.0, 2.0, math.pi / 2, 10.0)
    unknown = tracked(4, 9.0, 2.0, math.pi / 2, 10.0)
    unknown["kinematics"]["orientation_availability"] = 0
    del unknown["kinematics"]["acceleration_with_covariance"]
    unknown["shape"] = {"type": 1, "dimensions": {"x": 0.6, "y": 0.0, "z": 1.7}}
    request = to_predict_request(AutowarePredictRequest.model_validate(body(7.25, [obj, unknown])))
    assert request.timestamp == 7.25 and request.frame_id == "map"
    v, u = request.vehicles
    assert v.id == uuid_to_vehicle_id(obj["object_id"]["uuid"]) and (v.x, v.y) == (1.0, 2.0)
    np.testing.assert_allclose([v.vx, v.vy, v.ax, v.ay], [0.0, 10.0, 0.0, 0.5], atol=1e-12)
    assert v.heading is not None and math.isclose(v.heading, math.pi / 2)
    assert (v.length, v.width) == (4.4, 1.8)
    assert u.heading is None and u.ax is None and u.ay is None  # derived by the session
    assert (u.length, u.width) == (0.6, 0.6)  # a cylinder's diameter


# ---- the route


def test_an_autoware_request_round_trips_every_field(client: TestClient) -> None:
    sent = body(12.4, scene(12.4), session_id="aw")
    r = client.post(ROUTE, json=sent)
    assert r.status_code == 200, r.text
    answer = r.json()
    assert answer["header"] == sent["header"]
    assert len(answer["objects"]) == 2
    for obj, got in zip(sent["objects"], answer["objects"], strict=True):
        kin, got_kin = obj["kinematics"], got["kinematics"]
        assert got["object_id"] == obj["object_id"]
        assert got["existence_probability"] == obj["existence_probability"]
        assert got["classification"] == obj["classification"]
        assert got["shape"] == obj["shape"]
        assert got_kin["initial_pose_with_covariance"] == kin["pose_with_covariance"]
        assert got_kin["initial_twist_with_covariance"] == kin["twist_with_covariance"]
        assert (
            got_kin["initial_acceleration_with_covariance"] == kin["acceleration_with_covariance"]
        )
        (path,) = got_kin["predicted_paths"]  # no history yet: one kinematic path
        assert path["time_step"] == {"sec": 0, "nanosec": 200_000_000}
        assert path["confidence"] == 1.0
        assert len(path["path"]) == 26 and path["path"][0] == kin["pose_with_covariance"]["pose"]
        assert {p["position"]["z"] for p in path["path"]} == {1.25}
    citf = answer["citf"]
    assert [o["source"] for o in citf["objects"]] == ["kinematic", "kinematic"]
    assert citf["objects"][0]["maneuver_probabilities"] is None
    assert citf["session_id"] == "aw" and citf["pending"] == []
    assert set(citf["timing"]) == {"features_ms", "queue_ms", "inference_ms", "total_ms"}


def test_a_body_frame_twist_moves_the_object_along_its_heading(client: TestClient) -> None:
    answer = client.post(ROUTE, json=body(12.4, scene(12.4))).json()
    path = answer["objects"][1]["kinematics"]["predicted_paths"][0]["path"]
    end = path[-1]
    np.testing.assert_allclose(
        [end["position"]["x"], end["position"]["y"]], [50.0, 5.0 + 10.0 * 12.4 + 50.0], atol=1e-9
    )
    q = end["orientation"]
    assert math.isclose(yaw_from_quaternion(q["x"], q["y"], q["z"], q["w"]), math.pi / 2)


def _poses(obj: dict) -> list[np.ndarray]:
    return [np.array([[p["position"]["x"], p["position"]["y"]] for p in path["path"]])
            for path in obj["kinematics"]["predicted_paths"]]  # fmt: skip


def test_model_paths_equal_the_compact_answer(client: TestClient) -> None:
    """Once 3 s are tracked, the same session fed in both forms gives the same paths."""
    compact_answer: dict = {}
    answer: dict = {}
    for f in range(0, 36, 2):  # 5 Hz for 3.4 s
        t = f / 10
        sent = body(t, scene(t), session_id="aw-model", max_paths=3)
        answer = client.post(ROUTE, json=sent).json()
        compact = to_predict_request(AutowarePredictRequest.model_validate(sent))
        compact_body = {**compact.model_dump(exclude_none=True), "session_id": "compact"}
        compact_answer = client.post("/v1/predict", json=compact_body).json()
    assert [o["source"] for o in answer["citf"]["objects"]] == ["model", "model"]
    for got, want in zip(answer["objects"], compact_answer["objects"], strict=True):
        assert len(got["kinematics"]["predicted_paths"]) == 3
        for poses, path in zip(_poses(got), want["predicted_paths"], strict=True):
            xy = np.array([[p["x"], p["y"]] for p in path["path"]])
            np.testing.assert_allclose(poses[1:], xy, atol=2e-6)  # compact: 6 decimals
        confidences = [p["confidence"] for p in got["kinematics"]["predicted_paths"]]
        assert confidences == [p["confidence"] for p in want["predicted_paths"]]
    extras = answer["citf"]["objects"][0]
    assert (
        extras["maneuver_probabilities"] == compact_answer["objects"][0]["maneuver_probabilities"]
    )
    assert extras["flags"] == {"interpolated": False, "track_restarted": False}


def test_pending_objects_come_back_without_paths(client: TestClient) -> None:
    sent = body(1.0, scene(1.0), kinematic_fallback=False)
    answer = client.post(ROUTE, json=sent).json()
    assert [o["kinematics"]["predicted_paths"] for o in answer["objects"]] == [[], []]
    assert answer["citf"]["pending"] == [o["object_id"] for o in sent["objects"]]
    assert answer["citf"]["objects"][0] == {
        "source": None,
        "maneuver_probabilities": None,
        "flags": None,
    }


def _bad(mutate: Any) -> dict[str, Any]:
    sent = body(5.0, scene(5.0), session_id="bad")
    mutate(sent)
    return sent


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda b: b["objects"][0]["object_id"].update(uuid=[1, 2]), "objects[0].object_id.uuid"),
        (lambda b: b["objects"][1]["object_id"].update(uuid=[256] * 16),
         "objects[1].object_id.uuid[0]"),
        (lambda b: b["objects"][0]["kinematics"]["pose_with_covariance"]["pose"].update(
            orientation={"x": 0.0, "y": 0.0, "z": 0.0, "w": 0.0}),
         "objects[0].kinematics.pose_with_covariance.pose.orientation"),
        (lambda b: b["objects"][1].update(object_id=b["objects"][0]["object_id"]),
         "objects[1].object_id"),
        (lambda b: b["objects"][0]["kinematics"]["pose_with_covariance"].update(covariance=[0.0]),
         "objects[0].kinematics.pose_with_covariance.covariance"),
        (lambda b: b["header"]["stamp"].update(nanosec=10**9), "header.stamp.nanosec"),
        (lambda b: b["objects"][0]["kinematics"].update(
            pose_with_covariance={"pose": {"position": {"x": 1.0, "y": 2.0},
                                           "orientation": _quat(math.pi / 4)}},
            twist_with_covariance={"twist": {"linear": {"x": 900.0, "y": 900.0}}}),
         "objects[0].kinematics.twist_with_covariance.twist.linear"),
        (lambda b: b["objects"][0].update(extra=1), "objects[0].extra"),
    ],
)  # fmt: skip
def test_bad_input_names_the_autoware_field(client: TestClient, mutate: Any, field: str) -> None:
    r = client.post(ROUTE, json=_bad(mutate))
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert error["field"] == field and "vehicles" not in error["message"]
    assert client.get("/v1/sessions/bad").status_code == 404  # no session was made


def test_a_stale_stamp_is_refused_and_the_session_kept(client: TestClient) -> None:
    first = body(5.0, scene(5.0), session_id="keep")
    assert client.post(ROUTE, json=first).status_code == 200
    stale = copy.deepcopy(first)
    r = client.post(ROUTE, json=stale)
    assert r.status_code == 409 and r.json()["error"]["field"] == "header.stamp"
    info = client.get("/v1/sessions/keep").json()
    assert info["snapshots"] == 1 and info["last_timestamp"] == 5.0


def test_keys_and_session_owners_hold_for_the_autoware_route(
    model_dir: Path, model: ExportedModel
) -> None:
    sent = body(3.0, scene(3.0), session_id="owned")
    with make_client(model_dir, model, api_keys=entries()) as c:
        assert c.post(ROUTE, json=sent).status_code == 401
        assert c.post(ROUTE, json=sent, headers=bearer(KEY_A)).status_code == 200
        assert c.get("/v1/sessions/owned", headers=bearer(KEY_B)).status_code == 404
        assert c.get("/v1/sessions/owned", headers=bearer(KEY_A)).json()["snapshots"] == 1
