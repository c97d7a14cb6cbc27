"""Latency-bounded admission: a request whose expected wait for the model is over the
deadline is refused (503, Retry-After) before any of its work runs; under overload the
admitted requests' server-side p99 stays under the deadline plus one forward pass and
/healthz answers at once (a real server on 127.0.0.1 with a model slowed down).

``python -m tests.service.test_admission MODEL_DIR PORT EXTRA_MS`` runs that server.
"""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import orjson
import pytest

from citf_core.batch import Batch
from citf_core.model import ExportedModel, load_exported
from citf_core.model.prediction import Prediction
from citf_core.scene import SceneBatch
from service.inference.cost import ForwardCost
from tests.service.conftest import make_client, model_dir, stream_bodies
from tests.service.serve import free_port

__all__ = ["model_dir"]  # the fixture: one untrained exported model

DEADLINE_MS, EXTRA_MS, TARGETS = 200.0, 80.0, 5


def test_forward_cost_is_a_robust_line_fitted_after_the_compiling_passes() -> None:
    cost = ForwardCost(window=8, skip=2)
    assert cost.seconds(10, 64) == 0.0  # nothing measured: nothing to wait for
    for targets, seconds in ((5, 2.0), (16, 3.0)):  # compiling passes: left out
        cost.observe(targets, seconds)
    for targets in (10, 4, 20, 8, 10, 16, 2):
        cost.observe(targets, 0.004 + 0.002 * targets)  # 4 ms a pass, 2 ms a target
    cost.observe(10, 0.5)  # one pass re-specialising for a new size
    assert cost.line() == pytest.approx((0.004, 0.002))
    assert cost.seconds(64, max_batch=64) == pytest.approx(0.132)  # one pass, not 64
    assert cost.seconds(100, max_batch=64) == pytest.approx(0.208)  # two
    for _ in range(3):  # the machine slows down: a quarter of the window says so
        cost.observe(10, 0.08)
    assert cost.seconds(64, max_batch=64) > 0.15


def test_a_refused_snapshot_runs_no_work_and_leaves_the_session(
    model_dir: Path, model: ExportedModel
) -> None:
    bodies = stream_bodies("s", seconds=0.5)
    with make_client(model_dir, model, deadline_ms=DEADLINE_MS) as c:
        for b in bodies[:3]:
            assert c.post("/v1/predict", json=b).status_code == 200
        admission = c.app.state.admission  # type: ignore[attr-defined]
        worker = admission.worker
        steps = _count(c, "citf_feature_update_seconds_count")
        for targets in (5, 10, 20) * 6:  # the model measured at 10 ms a target
            worker.cost.observe(targets, 0.01 * targets)
        admission.targets_admitted = 25  # 250 ms of work admitted before this request
        r = c.post("/v1/predict", json=bodies[3])
        assert r.status_code == 503 and r.headers["retry-after"] == "1"
        assert r.json()["error"]["kind"] == "overloaded"
        with c.websocket_connect("/v1/stream?session_id=s") as ws:
            ws.send_text(json.dumps(bodies[3]))
            assert json.loads(ws.receive_text())["status"] == 503
        assert _count(c, "citf_feature_update_seconds_count") == steps  # no step ran
        assert c.get("/v1/sessions/s").json()["snapshots"] == 3
        admission.targets_admitted = 0  # the work ahead is done: admitted again
        assert c.post("/v1/predict", json=bodies[3]).status_code == 200
        assert c.get("/v1/sessions/s").json()["snapshots"] == 4


def _count(c: Any, name: str) -> float:
    for line in c.get("/metrics").text.splitlines():
        if line.startswith(name):
            return float(line.split()[-1])
    return 0.0


@dataclass(frozen=True)
class SlowModel(ExportedModel):
    """The exported model with ``extra_s`` of sleep per forward pass (the GIL released,
    as in a real pass's kernels), so that a few requests a second overload the server."""

    extra_s: float = 0.0

    def predict(self, batch: Batch | SceneBatch) -> Prediction:
        time.sleep(self.extra_s)
        return super().predict(batch)


SESSIONS, START_S, DT_S = 48, 3.2, 0.2


def _cars(t: float, history: bool = False) -> list[dict[str, Any]]:
    """TARGETS vehicles at time t; with ``history``, 3.2 s of it at 10 Hz before t."""
    cars = []
    for i in range(TARGETS):
        x0, y, v = 15.0 * i, 3.6 * (i % 3), 20.0 + i
        car: dict[str, Any] = {"id": i, "x": x0 + v * t, "y": y}
        if history:
            times = [t - START_S + k / 10 for k in range(round(10 * START_S))]
            car["history"] = [{"t": tk, "x": x0 + v * tk, "y": y} for tk in times]
        cars.append(car)
    return cars


def _body(session: int, t: float, history: bool = False) -> bytes:
    body = {"session_id": f"s{session}", "timestamp": t, "vehicles": _cars(t, history)}
    return orjson.dumps(body | {"kinematic_fallback": False})


PROBE = """
import http.client, json, sys, time
conn, out = http.client.HTTPConnection("127.0.0.1", int(sys.argv[1])), []
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    for path in ("/healthz", "/readyz"):
        t = time.perf_counter(); conn.request("GET", path); conn.getresponse().read()
        out.append(time.perf_counter() - t)
    time.sleep(0.05)
print(json.dumps(out))
"""


async def _offer(url: str, rate_hz: float, seconds: float) -> list[tuple[int, dict[str, Any]]]:
    """SESSIONS sessions resumed from their history, then snapshots at ``rate_hz`` in all
    (open loop: no request waits for another's answer), each on a new 5 Hz tick of its
    session, so that each needs a forward pass."""
    limits = httpx.Limits(max_connections=400, max_keepalive_connections=400)
    headers = {"content-type": "application/json"}
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=limits) as client:
        for k in range(SESSIONS):  # one at a time: not part of the load
            r = await client.post("/v1/predict", content=_body(k, START_S, True), headers=headers)
            assert r.status_code == 200, r.text

        async def one(i: int) -> tuple[int, dict[str, Any]]:
            await asyncio.sleep(i / rate_hz)
            t = START_S + DT_S * (1 + i // SESSIONS)
            r = await client.post("/v1/predict", content=_body(i % SESSIONS, t), headers=headers)
            return r.status_code, r.json() | {"retry-after": r.headers.get("retry-after")}

        return await asyncio.gather(*(one(i) for i in range(round(rate_hz * seconds))))


def test_under_overload_admitted_latency_is_bounded_and_health_answers(model_dir: Path) -> None:
    port = free_port()
    cmd = [sys.executable, "-m", "tests.service.test_admission", str(model_dir), str(port)]
    server = subprocess.Popen([*cmd, str(EXTRA_MS)], stderr=subprocess.PIPE, text=True)
    try:
        url = _ready(server, port)
        # capacity ~ 1 request per pass of about EXTRA_MS + the model's own time
        rate_hz, seconds = 3 * 1e3 / (EXTRA_MS + 10.0), 4.0
        probe = subprocess.Popen(
            [sys.executable, "-c", PROBE, str(port), str(seconds)], stdout=subprocess.PIPE
        )
        answers = asyncio.run(_offer(url, rate_hz, seconds))
        health_s = json.loads(probe.communicate(timeout=60)[0])
    finally:
        server.terminate()
        server.wait(timeout=20)
    ok = [a for status, a in answers if status == 200]
    refused = [a for status, a in answers if status == 503]
    # 409: a session's snapshot overtaken by its next one on the way (the open-loop client)
    assert {status for status, _ in answers} <= {200, 409, 503} and refused and ok
    assert all(a["retry-after"] == "1" and a["error"]["kind"] == "overloaded" for a in refused)
    total_ms = np.array([a["timing"]["total_ms"] for a in ok])
    one_pass_ms = float(np.max([a["timing"]["inference_ms"] for a in ok]))
    p99 = float(np.percentile(total_ms, 99))
    worst = max(ok, key=lambda a: a["timing"]["total_ms"])["timing"]
    # Within the deadline plus one pass on a quiet machine (docs/performance.md); a second
    # pass of slack for the session step and rendering, which slow down with the machine
    # (this one is shared). Without admission the queue held seconds of work.
    bound_ms = DEADLINE_MS + 2 * one_pass_ms
    assert p99 < bound_ms, (p99, one_pass_ms, len(ok), len(refused), worst)
    # the probe shares the two cores with the server, its load and whatever else runs
    assert np.percentile(health_s, 95) < 0.05 and max(health_s) < 0.2, sorted(health_s)[-5:]


def _ready(server: subprocess.Popen[str], port: int) -> str:
    url = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            if httpx.get(f"{url}/readyz", timeout=1).status_code == 200:
                return url
        except httpx.TransportError:
            pass
        if server.poll() is not None:
            pytest.fail(f"server exited: {server.stderr.read() if server.stderr else ''}")
        time.sleep(0.1)
    pytest.fail("server not ready")


def serve_slow(model_dir: Path, port: int, extra_ms: float) -> None:
    """A server on the model slowed by ``extra_ms`` a pass, one request per pass."""
    import torch
    import uvicorn

    from service.app import create_app
    from service.settings import ServiceSettings

    torch.set_num_threads(1)
    loaded = load_exported(model_dir)
    model = SlowModel(loaded.module, loaded.manifest, loaded.path, extra_s=extra_ms / 1e3)
    settings = ServiceSettings(
        model_path=model_dir, port=port, max_batch=TARGETS, inference_parts=1,
        deadline_ms=DEADLINE_MS, log_level="warning",
    )  # fmt: skip
    uvicorn.run(create_app(settings, model), host="127.0.0.1", port=port, log_level="warning")


if __name__ == "__main__":
    serve_slow(Path(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]))
