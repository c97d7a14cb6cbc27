"""WS /v1/stream: same answers as POST, errors on the socket, session survives reconnect."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.service.conftest import stream_bodies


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
