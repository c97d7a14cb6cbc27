"""WS /v1/stream: same answers as POST, errors on the socket, session survives reconnect."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from tests.service.conftest import make_client, stream_bodies


def strip(answer: dict) -> dict:
    return {k: v for k, v in answer.items() if k not in ("timing", "session_id")}


def test_stream_equals_post_and_survives_bad_messages_and_reconnects(client: TestClient) -> None:
    bodies = stream_bodies(None)
    posted = [client.post("/v1/predict", json={**b, "session_id": "p"}).json() for b in bodies]
    streamed = []
    with client.websocket_connect("/v1/stream?session_id=w") as ws:
        for b in bodies[:20]:
            ws.send_json(b)
            streamed.append(ws.receive_json())
        ws.send_text('{"timestamp": 5, "vehicles": [')
        error = ws.receive_json()
        assert error["status"] == 422 and error["error"]["kind"] == "malformed_json"
        ws.send_json(bodies[5])
        stale = ws.receive_json()
        assert stale["status"] == 409 and stale["error"]["field"] == "timestamp"
    with client.websocket_connect("/v1/stream?session_id=w") as ws:  # reconnect
        for b in bodies[20:]:
            ws.send_json(b)
            streamed.append(ws.receive_json())
    assert len(streamed[-1]["objects"]) == 5
    assert [strip(a) for a in streamed] == [strip(a) for a in posted]


def test_binary_frames_carry_json_and_bad_ones_are_answered_in_band(client: TestClient) -> None:
    bodies = stream_bodies(None, seconds=0.3)
    with client.websocket_connect("/v1/stream?session_id=b") as ws:
        ws.send_bytes(json.dumps(bodies[0]).encode())  # closed the socket (1006) before
        assert ws.receive_json()["session_id"] == "b"
        ws.send_bytes(b"\xff\xfe not UTF-8")
        error = ws.receive_json()
        assert error["status"] == 422 and error["error"]["field"] == "body"
        ws.send_json({**bodies[1], "session_id": "other"})
        error = ws.receive_json()
        assert error["status"] == 422 and error["error"]["field"] == "session_id"
        ws.send_json({**bodies[1], "session_id": "b"})
        assert ws.receive_json()["header"]["stamp"] == bodies[1]["timestamp"]


@pytest.mark.parametrize("session_id", ["", "x" * 200, "a%20b", "%C3%A9"])
def test_a_session_id_post_would_refuse_is_refused_and_the_socket_closed(
    client: TestClient, session_id: str
) -> None:
    with client.websocket_connect(f"/v1/stream?session_id={session_id}") as ws:
        error = ws.receive_json()
        assert error["status"] == 422 and error["error"]["field"] == "session_id"
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_json()
        assert closed.value.code == 1008
    assert len(client.app.state.store) == 0


def test_a_message_over_the_limit_gets_413_and_the_socket_stays_open(model_dir, model) -> None:
    with make_client(model_dir, model, max_body_bytes=1024) as client:
        bodies = stream_bodies(None, seconds=0.1)
        with client.websocket_connect("/v1/stream?session_id=big") as ws:
            ws.send_text(json.dumps({**bodies[0], "frame_id": "x" * 2000}))
            error = ws.receive_json()
            assert error["status"] == 413 and error["error"]["field"] == "body"
            ws.send_json(bodies[0])
            assert ws.receive_json()["session_id"] == "big"
