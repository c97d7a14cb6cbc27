"""Targets without 3 s of history get a kinematic path, flagged, unless the request opts out."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

from citf_core.model.kinematic import DEFAULT_SIGMA
from tests.service.conftest import stream_bodies, vehicles

# the first request of docs/service.md
DOCS_REQUEST = {
    "session_id": "av-17", "timestamp": 12.4, "frame_id": "map",
    "vehicles": [{"id": 1, "x": 10.0, "y": 2.0, "vx": 20.0, "vy": 0.0, "heading": 0.0,
                  "history": [{"t": 12.3, "x": 8.0, "y": 2.0}]},
                 {"id": 2, "x": 40.0, "y": 5.5}],
    "targets": [1],
}  # fmt: skip


def _counter(text: str, name: str) -> float:
    for family in text_string_to_metric_families(text):
        if family.name == name:
            return sum(s.value for s in family.samples if s.name.endswith("_total"))
    raise AssertionError(f"no {name} metric")


def test_the_docs_first_request_gets_a_kinematic_prediction(client: TestClient) -> None:
    r = client.post("/v1/predict", json=DOCS_REQUEST)
    assert r.status_code == 200, r.text
    answer = r.json()
    assert answer["pending"] == []
    (obj,) = answer["objects"]
    assert obj["object_id"] == 1 and obj["source"] == "kinematic"
    assert obj["maneuver_probabilities"] is None
    (path,) = obj["predicted_paths"]
    assert path["confidence"] == 1.0 and path["lateral"] is None and path["longitudinal"] is None
    assert path["time_step"] == 0.2
    points = path["path"]
    assert len(points) == 25
    t = np.array([p["t"] for p in points])
    np.testing.assert_allclose(t, 0.2 * np.arange(1, 26))
    np.testing.assert_allclose([p["x"] for p in points], 10.0 + 20.0 * t, atol=1e-6)
    np.testing.assert_allclose([p["y"] for p in points], 2.0, atol=1e-6)
    along, across = DEFAULT_SIGMA.along_across_m(t)  # moving along +x
    np.testing.assert_allclose([p["sigma_x"] for p in points], along, atol=1e-6)
    np.testing.assert_allclose([p["sigma_y"] for p in points], across, atol=1e-6)
    assert obj["flags"] == {"interpolated": False, "track_restarted": False}


def test_kinematic_fallback_false_keeps_them_pending(client: TestClient) -> None:
    body = {**DOCS_REQUEST, "session_id": None, "kinematic_fallback": False}
    answer = client.post("/v1/predict", json=body).json()
    assert answer["objects"] == [] and answer["pending"] == [1]


def test_a_vehicle_without_velocity_waits_for_its_second_observation(client: TestClient) -> None:
    first = {"session_id": "v", "timestamp": 1.0, "vehicles": [{"id": 7, "x": 0.0, "y": 0.0}]}
    answer = client.post("/v1/predict", json=first).json()
    assert answer["objects"] == [] and answer["pending"] == [7]
    second = {**first, "timestamp": 1.1, "vehicles": [{"id": 7, "x": 1.5, "y": 0.5}]}
    answer = client.post("/v1/predict", json=second).json()
    assert answer["pending"] == []
    (obj,) = answer["objects"]
    end = obj["predicted_paths"][0]["path"][-1]  # derived velocity (15, 5) m/s for 5 s
    np.testing.assert_allclose([end["x"], end["y"]], [1.5 + 75.0, 0.5 + 25.0], atol=1e-6)
    assert abs(end["rho"]) > 0.1  # the spread follows the motion, off the world axes


def test_model_answers_replace_kinematic_ones_once_the_history_is_full(
    client: TestClient,
) -> None:
    bodies = stream_bodies("full", seconds=3.4)
    newcomer = {"id": 50, "x": 900.0, "y": 0.0, "vx": 15.0, "vy": 0.0}
    bodies[-1] = {**bodies[-1], "vehicles": [*bodies[-1]["vehicles"], newcomer]}
    answers = [client.post("/v1/predict", json=b).json() for b in bodies]
    sources = [[o["source"] for o in a["objects"]] for a in answers]
    assert sources[0] == ["kinematic"] * 5
    assert sources[-1] == ["model"] * 5 + ["kinematic"]  # the model's, then kinematic ones
    assert [o["object_id"] for o in answers[-1]["objects"]] == [0, 1, 2, 3, 4, 50]
    assert all(o["maneuver_probabilities"] for o in answers[-1]["objects"][:5])


def test_max_paths_keeps_the_one_kinematic_path(client: TestClient) -> None:
    body = {"timestamp": 0.0, "vehicles": vehicles(0.0, 2), "max_paths": 3}
    objects = client.post("/v1/predict", json=body).json()["objects"]
    assert [len(o["predicted_paths"]) for o in objects] == [1, 1]


def test_metrics_count_kinematic_answers_apart(client: TestClient) -> None:
    for b in stream_bodies("m", seconds=3.0)[::2]:  # 5 Hz: 15 snapshots, the last one full
        client.post("/v1/predict", json=b)
    text = client.get("/metrics").text
    assert _counter(text, "citf_kinematic_predictions") == 15 * 5
    assert _counter(text, "citf_predictions") == 5


def test_a_non_boolean_fallback_is_refused_naming_it(client: TestClient) -> None:
    r = client.post("/v1/predict", json={**DOCS_REQUEST, "kinematic_fallback": "yes"})
    assert r.status_code == 422
    assert r.json()["error"]["field"] == "kinematic_fallback"
    assert client.get("/v1/sessions/av-17").status_code == 404  # nothing was created


def test_between_ticks_the_kinematic_path_starts_from_the_snapshot_itself(
    client: TestClient,
) -> None:
    for t in (0.0, 0.1):  # 0.1 s: between the 5 Hz ticks, the model's pass is reused
        body = {"session_id": "tick", "timestamp": t, "vehicles": vehicles(t, 1)}
        answer = client.post("/v1/predict", json=body).json()
    first = answer["objects"][0]["predicted_paths"][0]["path"][0]
    assert first["t"] == 0.2
    assert first["x"] == pytest.approx(20.0 * 0.1 + 20.0 * 0.2, abs=1e-6)  # x(0.1) + v 0.2 s
