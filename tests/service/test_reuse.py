"""A snapshot between two grid ticks reuses the session's last forward pass, exactly."""

from __future__ import annotations

import numpy as np
from prometheus_client.parser import text_string_to_metric_families

from tests.service.conftest import make_client, stream_bodies
from tests.service.test_sessions import paths


def _reused(text: str) -> float:
    for family in text_string_to_metric_families(text):
        if family.name == "citf_reused_predictions":
            return sum(s.value for s in family.samples if s.name.endswith("_total"))
    raise AssertionError("no citf_reused_predictions metric")


def test_between_ticks_answers_equal_a_fresh_forward(model_dir, model) -> None:
    bodies = stream_bodies("a", seconds=3.6)  # 10 Hz: every other snapshot is between ticks
    bodies = [{**b, "kinematic_fallback": False} for b in bodies]  # the model's answers only
    with make_client(model_dir, model) as c:
        store = c.app.state.store  # type: ignore[attr-defined]
        reused, fresh = [], []
        for b in bodies:
            r = c.post("/v1/predict", json=b)
            assert r.status_code == 200
            reused.append(r.json())
            fresh_body = {**b, "session_id": "b"}
            session_b = store.find("b")
            if session_b is not None:
                session_b.reusable = None  # force a new forward pass
            fresh.append(c.post("/v1/predict", json=fresh_body).json())
        text = c.get("/metrics").text
    ready = [i for i, a in enumerate(reused) if a["objects"]]
    assert len(ready) >= 6
    skipped = [i for i in ready if reused[i]["timing"]["inference_ms"] == 0.0]
    assert skipped, "no snapshot between ticks reused the forward pass"
    assert len(skipped) < len(ready)  # ticks still run the model
    for i in ready:
        np.testing.assert_array_equal(paths(reused[i]), paths(fresh[i]))
    assert _reused(text) == sum(len(reused[i]["objects"]) for i in skipped)


def _streamed(client, session_id: str) -> dict:
    """Stream 3.4 s of snapshots into ``session_id`` (full histories); the last body."""
    bodies = stream_bodies(session_id, seconds=3.4)
    for body in bodies:
        client.post("/v1/predict", json=body)
    return bodies[-1]


def test_a_new_tick_or_other_targets_run_the_model(model_dir, model) -> None:
    with make_client(model_dir, model) as c:
        last = _streamed(c, "s")
        later = {**last, "timestamp": last["timestamp"] + 0.05}  # same tick: reused
        assert c.post("/v1/predict", json=later).json()["timing"]["inference_ms"] == 0.0
        fewer = {**later, "timestamp": later["timestamp"] + 0.01, "targets": [0, 1]}
        answer = c.post("/v1/predict", json=fewer).json()
        assert answer["timing"]["inference_ms"] > 0.0  # other targets: a new pass
        assert [o["object_id"] for o in answer["objects"]] == [0, 1]


def test_a_vehicle_appearing_between_ticks_runs_the_model(model_dir, model) -> None:
    with make_client(model_dir, model) as c:
        last = _streamed(c, "n")
        newcomer = {"id": 99, "x": 500.0, "y": 0.0, "vx": 20.0, "vy": 0.0}
        later = {**last, "timestamp": last["timestamp"] + 0.05, "kinematic_fallback": False,
                 "vehicles": [*last["vehicles"], newcomer]}  # fmt: skip
        answer = c.post("/v1/predict", json=later).json()
        assert answer["pending"] == [99]
        assert answer["timing"]["inference_ms"] > 0.0  # conservative: a new track, a new pass


def _count_input_builds(monkeypatch) -> list[float]:  # type: ignore[no-untyped-def]
    """The snapshot times at which a session step builds model inputs, from now on."""
    import service.session.tick as tick

    built: list[float] = []
    original = tick.target_inputs

    def counting(session, snapshot, wanted):  # type: ignore[no-untyped-def]
        built.append(snapshot.timestamp_s)
        return original(session, snapshot, wanted)

    monkeypatch.setattr(tick, "target_inputs", counting)
    return built


def test_between_ticks_the_inputs_are_not_rebuilt(model_dir, model, monkeypatch) -> None:
    built = _count_input_builds(monkeypatch)
    with make_client(model_dir, model) as c:
        last = _streamed(c, "r")
        built.clear()
        later = {**last, "timestamp": last["timestamp"] + 0.05}  # same tick
        answer = c.post("/v1/predict", json=later).json()
    assert answer["timing"]["inference_ms"] == 0.0
    assert built == []  # neither the forward pass nor its inputs were made again
    assert answer["objects"] and not answer["pending"]


def test_a_vehicle_left_out_between_ticks_is_not_answered(model_dir, model) -> None:
    with make_client(model_dir, model) as c:
        last = _streamed(c, "o")
        later = {**last, "timestamp": last["timestamp"] + 0.05,
                 "vehicles": last["vehicles"][1:]}  # fmt: skip
        answer = c.post("/v1/predict", json=later).json()
    ids = [o["object_id"] for o in answer["objects"]]
    assert 0 not in ids and ids == [v["id"] for v in last["vehicles"][1:]]


def test_pending_only_sessions_stay_pending_between_ticks(model_dir, model, monkeypatch) -> None:
    built = _count_input_builds(monkeypatch)
    with make_client(model_dir, model) as c:
        first = stream_bodies("p", seconds=0.1)  # two snapshots: no full history yet
        first = [{**b, "kinematic_fallback": False} for b in first]
        answers = [c.post("/v1/predict", json=b).json() for b in first]
    assert all(not a["objects"] for a in answers)
    assert answers[-1]["pending"] == [v["id"] for v in first[-1]["vehicles"]]
    assert built == [0.0]  # the 0.1 s snapshot (same tick) reused the empty answer


def test_a_session_keeps_the_frames_not_the_input_arrays(model_dir, model) -> None:
    with make_client(model_dir, model) as c:
        _streamed(c, "m")
        kept = c.app.state.store.find("m").reusable  # type: ignore[attr-defined]
    assert kept is not None and kept.result is not None
    assert kept.inputs.inputs is None  # ~1 MB for 30 targets, not needed to answer again
    assert kept.inputs.origin_xy_m.shape == (len(kept.inputs.ids), 2)
