"""A real ``citf serve`` process (uvicorn) on 127.0.0.1 at a free port."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import stream_bodies


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(model_dir: Path) -> Iterator[str]:
    port = free_port()
    env = {**os.environ, "CITF_TORCH_THREADS": "1", "CITF_LOG_LEVEL": "warning"}
    cmd = [
        sys.executable,
        "-m",
        "citf_cli",
        "serve",
        "--model",
        str(model_dir),
        "--port",
        str(port),
    ]
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True)
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(300):
            try:
                if httpx.get(f"{url}/readyz", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if proc.poll() is not None:
                pytest.fail(f"server exited: {proc.stderr.read() if proc.stderr else ''}")
            time.sleep(0.1)
        yield url
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_real_server_predicts_and_reports_metrics(server: str) -> None:
    with httpx.Client(base_url=server, timeout=10) as c:
        assert c.get("/healthz").json() == {"status": "ok"}
        for b in stream_bodies("real"):
            r = c.post("/v1/predict", json=b)
            assert r.status_code == 200
        assert len(r.json()["objects"]) == 5
        assert c.get("/v1/model").json()["manifest"]["history_steps"] == 16
        bad = c.post("/v1/predict", content=b"{", headers={"content-type": "application/json"})
        assert bad.status_code == 422
        assert 'citf_requests_total{route="/v1/predict"} 36.0' in c.get("/metrics").text
