"""The replay client's pure parts: scenes, online accuracy, the resume rule; X-Replica."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from citf_client.resume import ResumeState
from service.client import Recording
from service.client.accuracy import displacement_errors, score_response
from tests.service.conftest import make_client


def straight(n_s: float = 6.0, v: float = 10.0) -> Recording:
    """Vehicle 1 at v m/s along x for n_s seconds at 10 Hz; vehicle 2 only for 1 s."""
    t1 = np.round(np.arange(0, n_s + 1e-9, 0.1), 3)
    t2 = t1[t1 <= 1.0]
    t = np.r_[t1, t2]
    ids = np.r_[np.ones(len(t1), int), np.full(len(t2), 2)]
    x = np.r_[v * t1, 50.0 + v * t2]
    zeros = np.zeros_like(t)
    cols = {"x": x, "y": zeros, "vx": np.full_like(t, v), "vy": zeros, "heading": zeros,
            "length": np.full_like(t, 4.5), "width": zeros}  # fmt: skip
    return Recording("r", t, ids, cols)


def response(object_id: int, xs: list[float], confidences: tuple[float, ...] = (1.0,)) -> dict:
    paths = [
        {"confidence": c, "path": [{"t": 0.2 * (j + 1), "x": x + k, "y": 0.0}
                                   for j, x in enumerate(xs)]}
        for k, c in enumerate(confidences)
    ]  # fmt: skip
    return {"objects": [{"object_id": object_id, "predicted_paths": paths}]}


def test_scenes_at_a_lower_rate_and_with_an_offset() -> None:
    rec = straight()
    assert [round(s.t_s, 3) for s in rec.scenes(2.0, 1.0, 1.0)] == [1.0, 1.5, 2.0]
    assert len(rec.scenes()) == 61
    first = rec.vehicles(rec.scenes()[0])
    assert [v["id"] for v in first] == [1, 2]
    assert "width" not in first[0] and first[0]["length"] == 4.5  # no size: not sent


def test_recording_rejects_arrays_of_other_shapes() -> None:
    rec = straight()
    with pytest.raises(ValueError, match="columns x"):
        Recording("bad", rec.t_s, rec.vehicle_id, {**rec.columns, "x": rec.columns["x"][:-1]})


@pytest.mark.parametrize(
    ("path", "truth", "ade", "fde"),
    [([[0, 0], [1, 0]], [[0, 0], [1, 0]], 0.0, 0.0),
     ([[0, 1], [1, 3]], [[0, 0], [1, 0]], 2.0, 3.0),
     ([[3, 4]], [[0, 0]], 5.0, 5.0)],
)  # fmt: skip
def test_displacement_errors(path: list, truth: list, ade: float, fde: float) -> None:
    assert displacement_errors(np.array(path, float), np.array(truth, float)) == (ade, fde)


def test_score_takes_the_most_likely_path_and_only_futures_in_the_recording() -> None:
    rec = straight(v=10.0)
    exact = [10.0 * (1.0 + 0.2 * (j + 1)) for j in range(5)]
    # Second path (1 m off, confidence 0.8) is the most likely one.
    acc = score_response(rec, 1.0, response(1, exact, (0.2, 0.8)))
    assert acc.count == 1 and acc.ade_m == pytest.approx(1.0) and acc.fde_m == pytest.approx(1.0)
    # Vehicle 2 leaves at t = 1 s: its future is not in the recording, so it is not scored.
    assert score_response(rec, 0.5, response(2, [55.0, 57.0, 59.0, 61.0, 63.0])).count == 0
    # Vehicle 1 ends at 6 s: a 1 s horizon from 5.5 s runs past the end.
    assert score_response(rec, 5.5, response(1, [57.0, 59.0, 61.0, 63.0, 65.0])).count == 0


def test_a_404_resumes_with_the_history_of_every_vehicle() -> None:
    state, vehicles = ResumeState(), [{"id": 1, "x": 0.0, "y": 0.0, "vx": 1.0, "vy": 0.0}]
    for k in range(40):
        body = state.body("s", 0.1 * k, vehicles)
        assert "history" not in body["vehicles"][0]
        state.on_answer(200, {"objects": [{"object_id": 1}], "pending": []}, {1})
    state.on_answer(502, None, {1})
    assert state.suspect
    assert not state.on_probe(404, None)
    body = state.body("s", 4.0, vehicles)
    history = body["vehicles"][0]["history"]
    assert [p["t"] for p in history] == pytest.approx([0.1 * k for k in range(6, 40)])
    assert all(p["t"] < 4.0 for p in history) and set(history[0]) == {"t", "x", "y", "vx", "vy"}
    state.on_answer(200, {"objects": [{"object_id": 1}], "pending": []}, {1})
    assert (state.lost, state.resumes, state.resume_next) == (1, 1, False)


def test_a_session_recreated_empty_elsewhere_is_deleted_and_resumed() -> None:
    state = ResumeState()
    for k in range(5):
        state.body("s", 0.1 * k, [{"id": 7, "x": 0.0, "y": 0.0}])
        state.on_answer(200, {"objects": [{"object_id": 7}], "pending": []}, {7})
    state.on_answer(200, {"objects": [], "pending": [7]}, {7})  # predicted, now pending
    assert state.suspect
    assert state.on_probe(200, {"snapshots": 1})  # fewer than our 6: delete, then resume
    assert state.resume_next and state.recreated == 1


def test_a_shed_request_or_a_healthy_probe_does_not_resume() -> None:
    state = ResumeState(applied=3)
    state.on_answer(503, {"error": {}}, {1})
    assert not state.suspect
    state.suspect = True
    assert not state.on_probe(200, {"snapshots": 9})
    assert not state.resume_next and not state.suspect


def test_replica_header_on_http_and_websocket(model_dir: Path, model: object) -> None:
    with make_client(model_dir, model, replica_name="citf-7") as c:  # type: ignore[arg-type]
        assert c.get("/healthz").headers["x-replica"] == "citf-7"
        assert c.get("/v1/sessions/nope").headers["x-replica"] == "citf-7"
        with c.websocket_connect("/v1/stream?session_id=w") as ws:
            ws.send_text("{")
            assert ws.receive_json()["status"] == 422
    with make_client(model_dir, model) as c:  # type: ignore[arg-type]
        assert "x-replica" not in c.get("/healthz").headers
