"""Every bad input of the issue: a 4xx naming the field, never a 5xx, state kept."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from unittest import mock

import pytest
from fastapi.testclient import TestClient

from tests.service.conftest import make_client, stream_bodies, vehicles

T = 3.5  # after the good stream of stream_bodies (ends at 3.4)


def body(**changes: object) -> dict:
    return {"session_id": "good", "timestamp": T, "vehicles": vehicles(T)} | changes


def dup() -> dict:
    v = vehicles(T)
    return body(vehicles=[*v, dict(v[1], x=999.0)])


def coincident() -> dict:
    v = vehicles(T)
    return body(vehicles=[*v, dict(v[2], id=77)])


def unordered_history() -> dict:
    v = vehicles(T)
    v[0]["history"] = [{"t": 3.0, "x": 0.0, "y": 0.0}, {"t": 2.9, "x": -1.0, "y": 0.0}]
    return body(session_id=None, vehicles=v)


CASES = [
    ("nan", '{"session_id":"good","timestamp":3.5,"vehicles":[{"id":1,"x":NaN,"y":0}]}',
     422, "vehicles[0].x"),
    ("inf", '{"session_id":"good","timestamp":3.5,"vehicles":[{"id":1,"x":0,"y":Infinity}]}',
     422, "vehicles[0].y"),
    ("missing", body(vehicles=[{"id": 1, "x": 1.0}]), 422, "vehicles[0].y"),
    ("wrong type", body(vehicles=[{"id": 1, "x": "far", "y": 0}]), 422, "vehicles[0].x"),
    ("missing timestamp", {"vehicles": []}, 422, "timestamp"),
    ("duplicate id", dup(), 422, "vehicles[5].id"),
    ("stale timestamp", body(timestamp=3.4), 409, "timestamp"),
    ("too many vehicles", body(vehicles=[{"id": i, "x": float(i), "y": 0.0} for i in range(31)]),
     413, "vehicles"),
    ("coincident", coincident(), 422, "vehicles[5].x"),
    ("unordered history", unordered_history(), 422, "vehicles[0].history[1].t"),
    ("an extra key named like a union member", body(vehicles=[{"id": 1, "x": 0, "y": 0, "str": 1}]),
     422, "vehicles[0].str"),  # the filter of pydantic's union tags dropped it
    ("unordered history, known session", {**unordered_history(), "session_id": "good"}, 422,
     "vehicles[0].history[1].t"),  # 200 before: a kept session ignored its history
    ("half a velocity", body(vehicles=[{"id": 1, "x": 0.0, "y": 0.0, "vx": 1.0}]), 422,
     "vehicles[0].vy"),
    ("unknown target", body(targets=[42]), 422, "targets[0]"),
    ("malformed json", '{"timestamp": 1, "vehicles": [', 422, "body"),
    ("id beyond int64", body(vehicles=[{"id": -(2**63) - 1, "x": 0.0, "y": 0.0}]), 422,
     "vehicles[0].id"),
    ("number as a string", body(vehicles=[{"id": 1, "x": "5", "y": 0}]), 422, "vehicles[0].x"),
    ("boolean timestamp", body(timestamp=True), 422, "timestamp"),
    ("boolean speed", body(vehicles=[{"id": 1, "x": 0, "y": 0, "vx": True, "vy": 0}]), 422,
     "vehicles[0].vx"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "payload", "status", "field"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_names_the_field_and_keeps_the_session(
    model_dir,
    model,
    case: str,
    payload: object,
    status: int,
    field: str,
) -> None:
    with make_client(model_dir, model, max_vehicles=30) as client:
        for good in stream_bodies("good"):
            assert client.post("/v1/predict", json=good).status_code == 200
        before = client.get("/v1/sessions/good").json()
        if isinstance(payload, str):
            r = client.post(
                "/v1/predict", content=payload, headers={"content-type": "application/json"}
            )
        else:
            r = client.post("/v1/predict", json=payload)
        assert r.status_code == status, r.text
        error = r.json()["error"]
        assert error["field"] == field and field in error["message"]
        assert client.get("/v1/sessions/good").json() == before
        after = client.post("/v1/predict", json=body())
        assert after.status_code == 200 and len(after.json()["objects"]) == 5


def test_body_too_large_is_413(model_dir, model) -> None:
    with make_client(model_dir, model, max_body_bytes=2048) as client:
        big = body(vehicles=vehicles(T, n=80))
        r = client.post("/v1/predict", json=big)
        assert r.status_code == 413 and r.json()["error"]["field"] == "body"


def test_unknown_session_is_404(client: TestClient) -> None:
    for method in ("get", "delete"):
        r = getattr(client, method)("/v1/sessions/nope")
        assert r.status_code == 404 and r.json()["error"]["field"] == "session_id"


def test_full_store_evicts_idle_sessions_or_answers_429(model_dir, model) -> None:
    with make_client(model_dir, model, max_sessions=2, session_evict_idle_s=60) as client:
        for sid in ("a", "b"):
            assert client.post("/v1/predict", json=body(session_id=sid)).status_code == 200
        r = client.post("/v1/predict", json=body(session_id="c"))
        assert r.status_code == 429 and r.json()["error"]["field"] == "session_id"
    with make_client(model_dir, model, max_sessions=2, session_evict_idle_s=0) as client:
        for sid in ("a", "b", "c"):
            assert client.post("/v1/predict", json=body(session_id=sid)).status_code == 200
        assert client.get("/v1/sessions/a").status_code == 404
        assert client.get("/v1/sessions/c").status_code == 200


def test_full_queue_is_503_with_retry_after(model_dir, model) -> None:
    import asyncio
    import threading

    import httpx

    from service.app import create_app
    from service.settings import ServiceSettings

    settings = ServiceSettings(model_path=model_dir, warmup=False, queue_size=1, max_batch=1)
    app = create_app(settings, model)
    gate = threading.Event()
    request = body(session_id=None, timestamp=3.2, vehicles=vehicles(3.2))
    for v in request["vehicles"]:
        v["history"] = [{"t": f / 10, **{k: vehicles(f / 10)[v["id"]][k] for k in "xy"}}
                        for f in range(32)]  # fmt: skip

    async def run() -> list[httpx.Response]:
        async with app.router.lifespan_context(app):
            worker = app.state.predictor.worker
            worker.model = _Blocking(model, gate)
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
                tasks = [asyncio.create_task(c.post("/v1/predict", json=request)) for _ in range(4)]
                await asyncio.sleep(1.0)
                gate.set()
                return await asyncio.gather(*tasks)

    answers = asyncio.run(run())
    codes = sorted(r.status_code for r in answers)
    assert 503 in codes and 200 in codes
    full = next(r for r in answers if r.status_code == 503)
    assert full.headers["retry-after"] == "1" and full.json()["error"]["kind"] == "overloaded"


class _Blocking:
    def __init__(self, model, gate) -> None:
        self.model, self.gate = model, gate

    def predict(self, batch):
        self.gate.wait(5)
        return self.model.predict(batch)


@contextlib.contextmanager
def _full_queue(client: TestClient) -> Iterator[None]:
    """The inference queue reads as full meanwhile. (Swapping in a jammed queue instead
    could hand the worker thread its stop marker, were it between two batches.)"""
    worker = client.app.state.predictor.worker  # type: ignore[attr-defined]
    with mock.patch.object(type(worker), "full", new_callable=mock.PropertyMock) as full:
        full.return_value = True
        yield


def test_full_queue_leaves_the_session_where_it_was(model_dir, model) -> None:
    with make_client(model_dir, model) as client:
        for b in stream_bodies("q", seconds=3.2):
            assert client.post("/v1/predict", json=b).status_code == 200
        before = client.get("/v1/sessions/q").json()
        with _full_queue(client):
            # 3.4 s crosses a 5 Hz tick: this answer needs the model
            late = {**body(session_id="q", timestamp=3.4), "vehicles": vehicles(3.4)}
            r = client.post("/v1/predict", json=late)
            assert r.status_code == 503 and r.headers["retry-after"] == "1"
            assert client.get("/v1/sessions/q").json() == before  # not advanced
        assert client.post("/v1/predict", json=late).status_code == 200  # the retry works


def test_full_queue_still_answers_between_ticks_from_the_last_pass(model_dir, model) -> None:
    with make_client(model_dir, model) as client:
        for b in stream_bodies("r", seconds=3.2):
            assert client.post("/v1/predict", json=b).status_code == 200
        with _full_queue(client):
            between = {**body(session_id="r", timestamp=3.3), "vehicles": vehicles(3.3)}
            r = client.post("/v1/predict", json=between)  # 3.3 s: still the 3.2 s tick
            assert r.status_code == 200 and r.json()["objects"]
            assert r.json()["timing"]["inference_ms"] == 0.0
            assert client.get("/v1/sessions/r").json()["last_timestamp"] == 3.3


def test_histories_at_too_many_distinct_times_are_413(model_dir, model) -> None:
    """Each distinct history time is a snapshot to replay on the event loop: staggered
    times per vehicle (50 x 200 took 19 s) are refused; shared times are not."""
    from tests.service.conftest import make_client

    with make_client(model_dir, model, max_history_points=40) as client:
        request = body(session_id=None, timestamp=3.2, vehicles=vehicles(3.2))
        for v in request["vehicles"]:  # 5 vehicles x 10 points at times of their own
            v["history"] = [
                {"t": f / 10 + v["id"] * 1e-3, **{k: vehicles(f / 10)[v["id"]][k] for k in "xy"}}
                for f in range(22, 32)
            ]
        refused = client.post("/v1/predict", json=request)
        assert refused.status_code == 413
        assert refused.json()["error"]["field"] == "vehicles.history"
        for v in request["vehicles"]:  # the same points at shared times: 10 times
            for f, point in zip(range(22, 32), v["history"], strict=True):
                point["t"] = f / 10
        assert client.post("/v1/predict", json=request).status_code == 200


def test_routing_and_unreadable_bodies_answer_in_the_error_contract(client) -> None:
    bad_utf8 = b'{"timestamp": 1.0, "vehicles": [{"id": "\xff", "x": 0, "y": 0}]}'
    for response, status, field in [
        (client.get("/v1/nowhere"), 404, "path"),
        (client.get("/v1/predict"), 405, "method"),
        (client.post("/v1/predict", content=bad_utf8, headers=JSON), 400, "body"),
        (
            client.post("/v1/predict", content=b"\x1f\x8b garbage",
                        headers={**JSON, "content-encoding": "gzip"}),
            400, "body",
        ),
    ]:  # fmt: skip
        assert response.status_code == status
        error = response.json()["error"]
        assert error["field"] == field and error["message"].startswith(f"{field}: "), error
    assert client.get("/v1/predict").headers["allow"] == "POST"


JSON = {"content-type": "application/json"}
