"""POST /v1/predict: response contract, time mapping, stateless mode, targets."""

from __future__ import annotations

import numpy as np
import orjson
from fastapi.testclient import TestClient

from tests.service.conftest import stream_bodies, vehicles


def post_all(client: TestClient, bodies: list[dict]) -> list[dict]:
    out = []
    for body in bodies:
        r = client.post("/v1/predict", json=body)
        assert r.status_code == 200, r.text
        out.append(r.json())
    return out


def xy(obj: dict, mode: int) -> np.ndarray:
    return np.array([[p["x"], p["y"]] for p in obj["predicted_paths"][mode]["path"]])


def test_response_follows_the_contract(client: TestClient) -> None:
    answers = post_all(client, stream_bodies("a"))
    first = answers[0]  # under 3 s of history: kinematic answers (test_kinematic.py)
    assert first["pending"] == [] and [o["source"] for o in first["objects"]] == ["kinematic"] * 5
    last = answers[-1]
    assert last["header"] == {"stamp": 3.4, "frame_id": "map"}
    assert last["pending"] == [] and [o["object_id"] for o in last["objects"]] == [0, 1, 2, 3, 4]
    obj = last["objects"][0]
    assert {o["source"] for o in last["objects"]} == {"model"}
    assert len(obj["predicted_paths"]) == 9
    assert abs(sum(p["confidence"] for p in obj["predicted_paths"]) - 1) < 1e-4
    assert set(obj["maneuver_probabilities"]["lateral"]) == {"keep", "left", "right"}
    path = obj["predicted_paths"][0]["path"]
    assert [round(p["t"], 6) for p in path] == [round(0.2 * j, 6) for j in range(1, 26)]
    assert all(p["sigma_x"] > 0 and abs(p["rho"]) < 1 for p in path)
    assert obj["flags"] == {"interpolated": False, "track_restarted": False}
    assert set(last["timing"]) == {"features_ms", "queue_ms", "inference_ms", "total_ms"}
    assert last["model"]["name"] == "citf-untrained"


def test_off_grid_snapshot_shifts_the_grid_prediction_by_interpolation(client: TestClient) -> None:
    bodies = stream_bodies("a", seconds=3.0)
    on_grid = post_all(client, bodies)[-1]  # t = 3.0: tick 15
    off = client.post(
        "/v1/predict", json={"session_id": "a", "timestamp": 3.05, "vehicles": vehicles(3.05)}
    ).json()  # same tick 15, a quarter step later
    for a, b in zip(on_grid["objects"], off["objects"], strict=True):
        for m in (0, 4):
            p = xy(a, m)
            nxt = np.vstack([p[1:], 2 * p[-1] - p[-2]])
            np.testing.assert_allclose(xy(b, m), p + 0.25 * (nxt - p), atol=1e-6)


def test_stateless_history_gives_the_session_answer(client: TestClient) -> None:
    bodies = stream_bodies("s")
    streamed = post_all(client, bodies)[-1]
    current = bodies[-1]
    for j, v in enumerate(current["vehicles"]):
        v["history"] = [
            {k: b["vehicles"][j][k] for k in ("x", "y", "vx", "vy")} | {"t": b["timestamp"]}
            for b in bodies[:-1]
        ]
    stateless = client.post("/v1/predict", json={**current, "session_id": None}).json()
    assert [o["object_id"] for o in stateless["objects"]] == [0, 1, 2, 3, 4]
    for a, b in zip(streamed["objects"], stateless["objects"], strict=True):
        np.testing.assert_allclose(xy(a, 0), xy(b, 0), atol=1e-5)
    # a lost session is resumed from the history under its id
    resumed = client.post("/v1/predict", json={**current, "session_id": "new"}).json()
    assert len(resumed["objects"]) == 5
    assert client.get("/v1/sessions/new").json()["last_timestamp"] == 3.4


def test_targets_select_and_gaps_are_flagged(client: TestClient) -> None:
    bodies = stream_bodies("g", seconds=4.0)
    for b in bodies[30:33]:  # vehicle 2 unseen for 0.3 s, across grid ticks
        b["vehicles"] = [v for v in b["vehicles"] if v["id"] != 2]
    last = post_all(client, bodies)[-1]
    flags = {o["object_id"]: o["flags"]["interpolated"] for o in last["objects"]}
    assert flags[2] is True and flags[0] is False
    body = {**bodies[-1], "timestamp": 4.1, "targets": [3, 1], "vehicles": vehicles(4.1)}
    r = client.post("/v1/predict", json=body).json()
    assert [o["object_id"] for o in r["objects"]] == [3, 1]


def test_timing_is_the_last_field_of_the_answer(client: TestClient) -> None:
    """bench/service.py reads ``timing`` off the end of each answer without parsing it."""
    for body in stream_bodies("t"):  # to an answer with objects and their path fragments
        r = client.post("/v1/predict", json=body)
    assert r.json()["objects"]
    assert list(r.json())[-1] == "timing"
    tail = r.content[r.content.rindex(b'"timing":') + 9 : -1]
    assert orjson.loads(tail) == r.json()["timing"]


def test_max_paths_keeps_the_most_probable_paths_first(client: TestClient) -> None:
    answers = {}
    for sid, extra in (("all", {}), ("top", {"max_paths": 3})):
        bodies = stream_bodies(sid)
        post_all(client, bodies[:-1])
        answers[sid] = post_all(client, [{**bodies[-1], **extra}])[0]["objects"]
    assert len(answers["top"]) == 5
    for whole, few in zip(answers["all"], answers["top"], strict=True):
        paths = sorted(whole["predicted_paths"], key=lambda p: -p["confidence"])[:3]
        assert len(few["predicted_paths"]) == 3
        assert [p["confidence"] for p in few["predicted_paths"]] == [p["confidence"] for p in paths]
        assert [p["path"] for p in few["predicted_paths"]] == [p["path"] for p in paths]


def test_max_paths_beyond_the_models_modes_is_refused(client: TestClient) -> None:
    body = {**stream_bodies("m")[0], "max_paths": 10}
    r = client.post("/v1/predict", json=body)
    assert r.status_code == 422 and "max_paths" in r.text
    assert client.post("/v1/predict", json={**body, "max_paths": 0}).status_code == 422
    assert client.get("/v1/sessions/m").status_code == 404  # nothing was kept
