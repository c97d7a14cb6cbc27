"""Issue 19's input cases: the session header, unaddressable ids, vehicle id forms, the
store's lock from the thread pool, no local paths in /v1/model."""

from __future__ import annotations

import dataclasses
import threading
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from citf_core.model import ExportedModel
from tests.service.conftest import make_client, stream_bodies, vehicles


def body(session_id: str | None = "s", t: float = 0.0, **changes: Any) -> dict[str, Any]:
    return {"session_id": session_id, "timestamp": t, "vehicles": vehicles(t)} | changes


def error(r: Any, status: int, field: str) -> dict[str, str]:
    assert r.status_code == status, r.text
    detail = r.json()["error"]
    assert detail["field"] == field and detail["message"].startswith(f"{field}: "), detail
    return detail


def test_a_session_header_that_is_not_the_body_session_is_400(client: TestClient) -> None:
    r = client.post("/v1/predict", json=body("b"), headers={"X-Session-Id": "a"})
    detail = error(r, 400, "session_id")
    assert "X-Session-Id" in detail["message"] and "'a'" in detail["message"]
    assert "'b'" in detail["message"] and detail["kind"] == "session_id_mismatch"
    assert client.get("/v1/sessions/b").status_code == 404  # nothing was created
    stateless = client.post("/v1/predict", json=body(None), headers={"X-Session-Id": "a"})
    error(stateless, 400, "session_id")
    same = client.post("/v1/predict", json=body("a"), headers={"X-Session-Id": "a"})
    assert same.status_code == 200
    assert client.post("/v1/predict", json=body("c")).status_code == 200  # no header: direct


def test_a_session_header_that_is_not_the_path_session_is_400(client: TestClient) -> None:
    assert client.post("/v1/predict", json=body("a")).status_code == 200
    for method in ("get", "delete"):
        r = getattr(client, method)("/v1/sessions/a", headers={"X-Session-Id": "b"})
        assert "X-Session-Id" in error(r, 400, "session_id")["message"]
    assert client.get("/v1/sessions/a", headers={"X-Session-Id": "a"}).status_code == 200


def test_a_stream_whose_header_is_not_its_session_is_refused_and_closed(
    client: TestClient,
) -> None:
    with client.websocket_connect("/v1/stream?session_id=a", headers={"X-Session-Id": "b"}) as ws:
        ws.send_json(body("a"))
        answer = ws.receive_json()
        assert answer["status"] == 400 and answer["error"]["field"] == "session_id"
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_json()
        assert closed.value.code == 1008
    with client.websocket_connect("/v1/stream?session_id=a", headers={"X-Session-Id": "a"}) as ws:
        ws.send_json(body("a"))
        assert "objects" in ws.receive_json()


@pytest.mark.parametrize("sid", [".", ".."])
def test_dot_segment_session_ids_are_422(client: TestClient, sid: str) -> None:
    detail = error(client.post("/v1/predict", json=body(sid)), 422, "session_id")
    assert "URL path" in detail["message"]
    with client.websocket_connect(f"/v1/stream?session_id={sid}") as ws:
        assert ws.receive_json()["error"]["field"] == "session_id"


@pytest.mark.parametrize("raw", ["%2E%2E", "%2E", "a%20b", "x" * 129])
def test_session_routes_refuse_ids_that_predict_refuses(client: TestClient, raw: str) -> None:
    for method in ("get", "delete"):
        error(getattr(client, method)(f"/v1/sessions/{raw}"), 422, "session_id")


@pytest.mark.parametrize(
    ("vid", "says"),
    [
        ("", "at least 1 character"),
        ("x" * 65, "at most 64 characters"),
        (1.5, "an integer or a string"),
        (True, "an integer or a string"),
        (None, "an integer or a string"),
        (2**63, "less than or equal to"),
    ],
)
def test_a_bad_vehicle_id_names_the_limits_of_its_own_kind(
    client: TestClient, vid: object, says: str
) -> None:
    v = vehicles(0.0, 2)
    v[1]["id"] = vid
    detail = error(client.post("/v1/predict", json=body(vehicles=v)), 422, "vehicles[1].id")
    assert says in detail["message"] and "valid integer" not in detail["message"]


def test_a_bad_target_id_names_the_limits_of_its_own_kind(client: TestClient) -> None:
    detail = error(client.post("/v1/predict", json=body(targets=[""])), 422, "targets[0]")
    assert "at least 1 character" in detail["message"]


def test_ids_1_and_string_1_in_one_snapshot_are_422(client: TestClient) -> None:
    v = vehicles(0.0, 3)
    v[2]["id"] = "1"
    detail = error(client.post("/v1/predict", json=body(vehicles=v)), 422, "vehicles")
    assert "1 and '1'" in detail["message"]
    assert client.get("/v1/sessions/s").status_code == 404
    v[2]["id"] = "01"  # another string: another vehicle
    assert client.post("/v1/predict", json=body(vehicles=v)).status_code == 200


def _blocked_while_locked(client: TestClient, call: Any) -> Any:
    """Run ``call`` in a thread while the test holds the store's lock: it must wait."""
    out: list[Any] = []
    thread = threading.Thread(target=lambda: out.append(call()))
    lock = client.app.state.store.lock  # type: ignore[attr-defined]
    with lock:
        thread.start()
        thread.join(0.3)
        assert thread.is_alive(), "the route did not wait for the store's lock"
    thread.join(10)
    return out[0]


def test_session_routes_and_metrics_take_the_store_lock(client: TestClient) -> None:
    for b in stream_bodies("locked", seconds=0.2):
        assert client.post("/v1/predict", json=b).status_code == 200
    got = _blocked_while_locked(client, lambda: client.get("/v1/sessions/locked"))
    assert got.status_code == 200 and got.json()["vehicles"] == 5
    text = _blocked_while_locked(client, lambda: client.get("/metrics")).text
    assert "citf_active_sessions 1.0" in text and "citf_tracked_vehicles 5.0" in text
    gone = _blocked_while_locked(client, lambda: client.delete("/v1/sessions/locked"))
    assert gone.status_code == 204


def test_model_route_shows_no_training_paths(model_dir: Path, model: ExportedModel) -> None:
    summary = {
        "data": ["/home/alice/citf/data/samples-us101", "data/samples-sumo30"],
        "val_data": ["C:\\Users\\alice\\samples"],
        "init": "runs/citf-default/last.pt",
        "epochs": 2,
        "train_config": {"model": "citf", "samples_dir": "/srv/train/samples", "seed": 0},
    }
    traced = dataclasses.replace(model, manifest={**model.manifest, "training_summary": summary})
    with make_client(model_dir, traced) as client:
        r = client.get("/v1/model")
    assert r.status_code == 200
    for path in ("alice", "samples-", "runs/", "/srv"):
        assert path not in r.text, path
    shown = r.json()["manifest"]["training_summary"]
    assert shown == {"epochs": 2, "train_config": {"model": "citf", "seed": 0}}
    assert r.json()["manifest"]["mode_names"] == list(model.mode_names)
