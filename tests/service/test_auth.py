"""Tenants: bearer keys (401), sessions owned by their key (404 to any other), per-key
rate and session limits (429), the WebSocket's key and Origin, the open mode."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse

from citf_cli.main import main
from citf_core.model import ExportedModel
from service.tenants import hash_key
from tests.service.conftest import make_client, stream_bodies, vehicles

KEY_A, KEY_B = "key-of-a-" + "x" * 20, "key-of-b-" + "y" * 20


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def entries(**limits: Any) -> str:
    """CITF_API_KEYS for tenants ``fleet-a`` (with ``limits``) and ``fleet-b``."""
    return json.dumps([
        {"name": "fleet-a", "sha256": hash_key(KEY_A), **limits},
        {"name": "fleet-b", "sha256": hash_key(KEY_B)},
    ])  # fmt: skip


@pytest.fixture
def keyed(model_dir: Path, model: ExportedModel) -> Iterator[TestClient]:
    with make_client(model_dir, model, api_keys=entries()) as c:
        yield c


def denial(client: TestClient, url: str, headers: dict[str, str]) -> WebSocketDenialResponse:
    """The HTTP answer that refused a WebSocket upgrade (the test fails if it was accepted)."""
    with (
        pytest.raises(WebSocketDenialResponse) as refused,
        client.websocket_connect(url, headers=headers),
    ):
        pass
    return refused.value


def test_a_missing_or_unknown_key_is_401_with_www_authenticate(keyed: TestClient) -> None:
    body = stream_bodies("s")[0]
    for headers in ({}, bearer("not-a-key"), {"Authorization": f"Basic {KEY_A}"}):
        r = keyed.post("/v1/predict", json=body, headers=headers)
        assert r.status_code == 401, headers
        assert r.headers["www-authenticate"] == "Bearer"
        assert r.json()["error"]["field"] == "authorization"
    assert keyed.get("/v1/model").status_code == 401
    assert keyed.get("/v1/sessions/s").status_code == 401
    assert keyed.post("/v1/predict", json=body, headers=bearer(KEY_A)).status_code == 200


def test_probes_and_metrics_need_no_key(keyed: TestClient) -> None:
    assert keyed.get("/healthz").json() == {"status": "ok", "auth": "keys"}
    assert keyed.get("/readyz").status_code == 200
    assert keyed.get("/metrics").status_code == 200


def test_another_key_can_neither_see_advance_nor_delete_a_session(keyed: TestClient) -> None:
    bodies = stream_bodies("victim", seconds=0.3)
    for b in bodies[:3]:
        assert keyed.post("/v1/predict", json=b, headers=bearer(KEY_A)).status_code == 200
    # the attack of issue 19: a far-future snapshot under the victim's id
    poison = {"session_id": "victim", "timestamp": 1e10, "vehicles": []}
    assert keyed.post("/v1/predict", json=poison, headers=bearer(KEY_B)).status_code == 200
    assert keyed.get("/v1/sessions/victim", headers=bearer(KEY_B)).json()["snapshots"] == 1
    assert keyed.delete("/v1/sessions/victim", headers=bearer(KEY_B)).status_code == 204
    r = keyed.get("/v1/sessions/victim", headers=bearer(KEY_B))
    assert r.status_code == 404 and r.json()["error"]["field"] == "session_id"
    assert keyed.delete("/v1/sessions/victim", headers=bearer(KEY_B)).status_code == 404
    # the owner's session is untouched: its next snapshot is accepted
    assert keyed.post("/v1/predict", json=bodies[3], headers=bearer(KEY_A)).status_code == 200
    info = keyed.get("/v1/sessions/victim", headers=bearer(KEY_A)).json()
    assert info["snapshots"] == 4 and info["last_timestamp"] == bodies[3]["timestamp"]


def test_a_stream_belongs_to_its_key(keyed: TestClient) -> None:
    body = stream_bodies("w")[0]
    with keyed.websocket_connect("/v1/stream?session_id=w", headers=bearer(KEY_A)) as ws:
        ws.send_text(json.dumps(body))
        assert "objects" in json.loads(ws.receive_text())
    with keyed.websocket_connect("/v1/stream?session_id=w", headers=bearer(KEY_B)) as ws:
        ws.send_text(json.dumps(body))  # the same timestamp: B's own, new session
        assert "objects" in json.loads(ws.receive_text())
    assert keyed.get("/v1/sessions/w", headers=bearer(KEY_A)).json()["snapshots"] == 1
    for headers in ({}, bearer("nope")):
        refusal = denial(keyed, "/v1/stream?session_id=w", headers)
        assert refusal.status_code == 401 and refusal.headers["www-authenticate"] == "Bearer"


def test_a_websocket_origin_must_be_allowed(model_dir: Path, model: ExportedModel) -> None:
    with make_client(model_dir, model, ws_origins="https://ops.example/") as c:
        for origin, allowed in (("https://ops.example", True), ("https://evil.example", False)):
            url = "/v1/stream?session_id=o"
            if allowed:
                with c.websocket_connect(url, headers={"Origin": origin}) as ws:
                    ws.send_text(json.dumps(stream_bodies("o")[0]))
                    assert "objects" in json.loads(ws.receive_text())
                continue
            assert denial(c, url, {"Origin": origin}).status_code == 403
        with c.websocket_connect("/v1/stream?session_id=p"):  # no Origin: not a browser
            pass


def test_a_keys_request_rate_is_limited(model_dir: Path, model: ExportedModel) -> None:
    keys = entries(rate_per_s=0.5)  # fleet-a: one request, then one per 2 s
    with make_client(model_dir, model, api_keys=keys, key_burst_s=2.0) as c:
        body = stream_bodies(None)[0]
        assert c.post("/v1/predict", json=body, headers=bearer(KEY_A)).status_code == 200
        r = c.post("/v1/predict", json=body, headers=bearer(KEY_A))
        assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1
        assert r.json()["error"]["kind"] == "rate_limited"
        assert c.post("/v1/predict", json=body, headers=bearer(KEY_B)).status_code == 200
        assert denial(c, "/v1/stream?session_id=r", bearer(KEY_A)).status_code == 429


def test_a_keys_sessions_are_limited_without_touching_others(
    model_dir: Path, model: ExportedModel
) -> None:
    keys = entries(max_sessions=2)
    with make_client(model_dir, model, api_keys=keys, session_evict_idle_s=60) as c:
        for sid in ("b1", "b2", "b3"):
            body = {"session_id": sid, "timestamp": 0.0, "vehicles": vehicles(0.0)}
            assert c.post("/v1/predict", json=body, headers=bearer(KEY_B)).status_code == 200
        for sid, status in (("a1", 200), ("a2", 200), ("a3", 429)):
            body = {"session_id": sid, "timestamp": 0.0, "vehicles": vehicles(0.0)}
            r = c.post("/v1/predict", json=body, headers=bearer(KEY_A))
            assert r.status_code == status, r.text
        assert r.json()["error"]["field"] == "session_id"
        assert c.get("/v1/sessions/b3", headers=bearer(KEY_B)).status_code == 200


def test_keys_rotate_when_the_file_changes(
    tmp_path: Path, model_dir: Path, model: ExportedModel, caplog: pytest.LogCaptureFixture
) -> None:
    file = tmp_path / "keys.json"
    file.write_text(json.dumps([{"name": "fleet-a", "sha256": hash_key(KEY_A)}]))
    body = stream_bodies(None)[0]
    with make_client(model_dir, model, api_keys_file=file) as c:
        assert c.post("/v1/predict", json=body, headers=bearer(KEY_A)).status_code == 200
        _rewrite(file, json.dumps([{"name": "fleet-a", "sha256": hash_key(KEY_B)}]))
        assert c.post("/v1/predict", json=body, headers=bearer(KEY_A)).status_code == 401
        assert c.post("/v1/predict", json=body, headers=bearer(KEY_B)).status_code == 200
        with caplog.at_level(logging.ERROR, logger="citf.service"):
            _rewrite(file, '[{"name": "fleet-a"')  # half written: the last good keys stay
            assert c.post("/v1/predict", json=body, headers=bearer(KEY_B)).status_code == 200
        assert "not reloaded" in caplog.text


def _rewrite(file: Path, text: str) -> None:
    """New contents and a modification time that surely differs from the last."""
    before = file.stat().st_mtime_ns
    file.write_text(text)
    os.utime(file, ns=(before + 10**9, before + 10**9))


def test_the_open_mode_says_it_is_open(
    model_dir: Path, model: ExportedModel, caplog: pytest.LogCaptureFixture
) -> None:
    with (
        caplog.at_level(logging.WARNING, logger="citf.service"),
        make_client(model_dir, model) as c,
    ):
        assert c.get("/healthz").json()["auth"] == "open"
        assert c.get("/v1/model").json()["auth"] == "open"
        r = c.post("/v1/predict", json=stream_bodies("s")[0], headers=bearer("anything"))
        assert r.status_code == 200
    assert "OPEN MODE" in caplog.text


def test_tenant_metrics_carry_the_name_never_the_key_or_session(keyed: TestClient) -> None:
    body = stream_bodies("secret-session-17")[0]
    keyed.post("/v1/predict", json=body, headers=bearer(KEY_A))
    keyed.post("/v1/predict", json=body, headers=bearer("wrong"))
    text = keyed.get("/metrics").text
    assert 'citf_tenant_requests_total{status="200",tenant="fleet-a"} 1.0' in text
    assert 'citf_tenant_sessions{tenant="fleet-a"} 1.0' in text
    assert 'citf_errors_total{kind="unauthorized"} 1.0' in text
    for secret in (KEY_A, hash_key(KEY_A), "secret-session-17", "wrong"):
        assert secret not in text


def test_a_key_file_that_cannot_be_read_stops_the_start(
    tmp_path: Path,
    model_dir: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / "keys.json"
    bad.write_text('[{"name": "a b", "sha256": "00"}]')
    for file in (tmp_path / "missing.json", bad):
        monkeypatch.setenv("CITF_API_KEYS_FILE", str(file))
        assert main(["serve", "--model", str(model_dir), "--port", "0"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(file) in err


def test_citf_keys_add_writes_a_hash_and_prints_a_key_that_works(
    tmp_path: Path, model_dir: Path, model: ExportedModel, capsys: pytest.CaptureFixture[str]
) -> None:
    file = tmp_path / "keys.json"
    assert main(["keys", "add", "--file", str(file), "--name", "fleet-c"]) == 0
    key = capsys.readouterr().out.strip()
    stored = json.loads(file.read_text())
    assert stored == [{"name": "fleet-c", "sha256": hash_key(key)}] and key not in file.read_text()
    with make_client(model_dir, model, api_keys_file=file) as c:
        r = c.post("/v1/predict", json=stream_bodies(None)[0], headers=bearer(key))
        assert r.status_code == 200
    assert main(["keys", "add", "--file", str(file), "--name", "no spaces"]) == 2
