"""The SDK against a real ``citf serve``: sync and async, HTTP and WebSocket, errors, resume."""

from __future__ import annotations

import asyncio

import httpx
import pytest

from citf_client import (
    AsyncCitfClient,
    CitfClient,
    CitfError,
    HistoryPoint,
    Prediction,
    Vehicle,
)
from citf_client.models import vehicle_dicts
from tests.citf_client.conftest import road, snapshots


def early(answer: Prediction) -> set[int | str]:
    """Targets without the model's prediction: pending, or a kinematic path where the
    service gives one."""
    kinematic = {o.object_id for o in answer.objects if o.source == "kinematic"}
    assert len(answer.by_model()) + len(kinematic) == len(answer.objects)
    return set(answer.pending) | kinematic


def with_history(vehicle_id: int, y_m: float) -> Vehicle:
    """A vehicle at 20 m/s with 3.2 s of 10 Hz history before t = 3.2 s."""
    past = [HistoryPoint(t=k / 10, x=2.0 * k, y=y_m) for k in range(32)]
    return Vehicle(id=vehicle_id, x=64.0, y=y_m, vx=20.0, vy=0.0, heading=0.0, history=past)


def test_a_stateless_request_with_history_is_predicted(server_url: str) -> None:
    with CitfClient(server_url) as client:
        answer = client.predict(3.2, [with_history(1, 0.0), with_history(2, 3.7)], max_paths=3)
    assert isinstance(answer, Prediction) and answer.pending == []
    assert len(answer.by_model()) == 2
    first = answer.get(1)
    assert first is not None and len(first.predicted_paths) == 3
    best = first.most_likely()
    assert best.confidence == max(p.confidence for p in first.predicted_paths)
    assert best.path[0].t == pytest.approx(0.2) and best.path[-1].t == pytest.approx(5.0)


@pytest.mark.parametrize("transport", ["http", "ws"])
def test_a_sync_session_predicts_once_it_has_three_seconds(server_url: str, transport: str) -> None:
    with CitfClient(server_url) as client, client.session(transport=transport) as session:  # type: ignore[arg-type]
        answers = list(session.stream(snapshots(3.4)))
        info = client.session_info(session.session_id)
    assert answers[0].by_model() == [] and early(answers[0]) == {1, 2}
    assert {o.object_id for o in answers[-1].by_model()} == {1, 2}
    assert info is not None and info.snapshots == len(answers)


@pytest.mark.parametrize("transport", ["http", "ws"])
def test_an_async_session_predicts_once_it_has_three_seconds(
    server_url: str, transport: str
) -> None:
    async def replay() -> list[Prediction]:
        async with (
            AsyncCitfClient(server_url) as client,
            client.session(transport=transport) as session,  # type: ignore[arg-type]
        ):
            return [a async for a in session.stream(snapshots(3.4))]

    answers = asyncio.run(replay())
    assert early(answers[0]) == {1, 2} and {o.object_id for o in answers[-1].by_model()} == {1, 2}


def test_a_refused_snapshot_is_a_citf_error_naming_the_field(server_url: str) -> None:
    bad = [{"id": 1, "x": "ten", "y": 0.0}]
    with CitfClient(server_url) as client, pytest.raises(CitfError) as info:
        client.predict(1.0, bad)
    assert info.value.status == 422 and info.value.field == "vehicles[0].x"


@pytest.mark.parametrize("transport", ["http", "ws"])
def test_an_unreachable_service_is_a_citf_error_without_status(transport: str) -> None:
    with CitfClient("http://127.0.0.1:9", timeout_s=2) as client:
        with pytest.raises(CitfError) as info:
            client.predict(0.0, road(0.0))
        assert info.value.status is None
        with client.session(transport=transport) as session, pytest.raises(CitfError):  # type: ignore[arg-type]
            session.send(0.0, road(0.0))


def test_a_session_lost_mid_stream_resumes_with_history(server_url: str) -> None:
    """The server forgets the session (a replica restarted): the client notices the
    predicted vehicles pending again, probes, and rebuilds it with the vehicles' history."""
    steps = snapshots(5.0)
    with CitfClient(server_url) as client, client.session() as session:
        answers = [session.send(t, v) for t, v in steps[:18]]
        assert answers[-1].by_model(), "predicted after 3.4 s"
        client.http.delete(f"/v1/sessions/{session.session_id}")
        after = [session.send(t, v) for t, v in steps[18:]]
    assert early(after[0]) == {1, 2}  # the recreated session is empty: no model prediction
    assert session.probes == 1 and session.state.recreated == 1 and session.state.resumes == 1
    assert {o.object_id for o in after[1].by_model()} == {1, 2}  # rebuilt from the history


def test_the_api_key_goes_with_every_request_and_handshake() -> None:
    seen: list[str | None] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request.headers.get("Authorization"))
        return httpx.Response(401, json={"error": {"kind": "auth", "field": "", "message": "no"}})

    client = CitfClient(
        "http://127.0.0.1:9", api_key="s3cret", http_transport=httpx.MockTransport(handler)
    )
    with client, pytest.raises(CitfError, match="401"):
        client.predict(0.0, road(0.0))
    assert seen == ["Bearer s3cret"]
    ws = client.session(transport="ws").transport
    assert ws.headers["Authorization"] == "Bearer s3cret"  # type: ignore[attr-defined]


def test_answers_come_uncompressed_unless_compress_is_asked(server_url: str) -> None:
    """Gzip costs the server a rendering's time again per answer: off by default, and the
    answer parsed the same either way."""
    bodies = []
    for compress in (False, True):
        with CitfClient(server_url, compress=compress) as client:
            r = client.http.post(
                "/v1/predict",
                json={"timestamp": 3.2, "vehicles": vehicle_dicts([with_history(1, 0.0)])},
            )
            assert r.status_code == 200
            assert r.headers.get("content-encoding") == ("gzip" if compress else None)
            bodies.append(client.predict(3.2, [with_history(1, 0.0)]))
    assert bodies[0].objects == bodies[1].objects


@pytest.mark.parametrize(
    ("url", "message"),
    [("ftp://x", "http:// or https://"), ("http://[::1", "not a valid URL"),
     ("http://127.0.0.1:99999", "port 99999")],
)  # fmt: skip
def test_a_bad_url_is_refused_up_front(url: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        CitfClient(url)
