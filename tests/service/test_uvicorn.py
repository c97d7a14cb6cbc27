"""A real ``citf serve`` process (uvicorn) on 127.0.0.1 at a free port."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import stream_bodies
from tests.service.serve import running_server


@pytest.fixture(scope="module")
def server(model_dir: Path) -> Iterator[str]:
    with running_server(model_dir) as port:
        yield f"http://127.0.0.1:{port}"


def test_real_server_predicts_and_reports_metrics(server: str) -> None:
    with httpx.Client(base_url=server, timeout=10) as c:
        assert c.get("/healthz").json() == {"status": "ok", "auth": "open"}
        for b in stream_bodies("real"):
            r = c.post("/v1/predict", json=b)
            assert r.status_code == 200
        assert len(r.json()["objects"]) == 5
        assert c.get("/v1/model").json()["manifest"]["history_steps"] == 16
        bad = c.post("/v1/predict", content=b"{", headers={"content-type": "application/json"})
        assert bad.status_code == 422
        assert 'citf_requests_total{route="/v1/predict"} 36.0' in c.get("/metrics").text
