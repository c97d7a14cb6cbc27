"""The compose topology from Debian's binaries: two replicas, nginx, Prometheus (loopback).

The tests of this module share one topology and run in file order; the last one kills a
replica.
"""

from __future__ import annotations

import asyncio
import json
import re
import shutil
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect

from service.client import Recording, ReplayConfig, run_replay
from service.client.replay import ReplayResult, RequestRecord, SessionPlan
from tests.ops.servers import (
    DOCKER,
    Replica,
    free_port,
    start_nginx,
    start_prometheus,
    start_replica,
    stop,
    wait_ready,
    wait_until,
)
from tests.requires import require


@pytest.fixture(autouse=True, scope="module")
def _binaries() -> None:
    """Skipped without nginx or prometheus, failed under CI (tests.requires). Module-scoped,
    so that it runs before the module-scoped ``topology`` that starts them."""
    nginx = shutil.which("nginx") is not None or Path("/usr/sbin/nginx").exists()
    require(nginx, "the nginx binary (apt-get install nginx; .ci/run does)")
    require(
        shutil.which("prometheus") is not None, "the prometheus binary (apt-get install prometheus)"
    )


@dataclass
class Topology:
    replicas: list[Replica]
    lb_url: str
    prometheus_url: str

    def replica(self, name: str) -> Replica:
        return next(r for r in self.replicas if r.name == name)


@pytest.fixture(scope="module")
def topology(model_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Topology]:
    tmp = tmp_path_factory.mktemp("ops")
    replicas = [start_replica(model_dir, n, tmp / f"{n}.log") for n in ("citf-a", "citf-b")]
    procs = [r.proc for r in replicas]
    try:
        for r in replicas:
            wait_ready(r)
        lb_port = free_port()
        (tmp / "nginx").mkdir()
        procs.append(start_nginx(tmp / "nginx", lb_port, [r.port for r in replicas]))
        (tmp / "prometheus").mkdir()
        targets = [f"127.0.0.1:{r.port}" for r in replicas]
        prom, prom_url = start_prometheus(tmp / "prometheus", targets)
        procs.append(prom)
        yield Topology(replicas, f"http://127.0.0.1:{lb_port}", prom_url)
    finally:
        for p in reversed(procs):
            stop(p)


def landing(lb_url: str, session_ids: list[str]) -> dict[str, str]:
    """Which replica nginx sends each session id to (GET /v1/sessions/{id}: 404 + X-Replica)."""
    out = {}
    with httpx.Client(base_url=lb_url, timeout=5) as c:
        for sid in session_ids:
            r = c.get(f"/v1/sessions/{sid}", headers={"X-Session-Id": sid})
            assert r.status_code == 404, r.text
            out[sid] = r.headers["X-Replica"]
    return out


def test_sessions_stick_to_one_replica_and_spread_over_both(
    topology: Topology, recording: Recording
) -> None:
    ids = [f"spread-{i}" for i in range(20)]
    first, again = landing(topology.lb_url, ids), landing(topology.lb_url, ids)
    assert first == again
    assert set(first.values()) == {"citf-a", "citf-b"}
    # The query parameter (the WebSocket's) hashes like the header.
    with httpx.Client(base_url=topology.lb_url, timeout=5) as c:
        for sid in ids[:6]:
            r = c.get("/v1/model", params={"session_id": sid})
            assert r.headers["X-Replica"] == first[sid]
    # A real replay, HTTP and WebSocket: every request of a session meets one replica.
    for transport, some in (("http", ids[:4]), ("ws", ids[4:8])):
        result = replay(topology, recording, some, transport, duration_s=2.0)
        for s in result.sessions:
            assert {r.status for r in s.requests} == {200}
            assert {r.replica for r in s.requests} == {first[s.session_id]}, s.session_id


def test_prometheus_scrapes_both_replicas_and_the_latency_histogram(topology: Topology) -> None:
    def query(expr: str) -> list[dict]:
        r = httpx.get(f"{topology.prometheus_url}/api/v1/query", params={"query": expr}, timeout=5)
        return r.json()["data"]["result"]

    def both_up() -> bool:
        up = query('up{job="citf"}')
        return len(up) == 2 and all(s["value"][1] == "1" for s in up)

    wait_until(both_up, 20, "both targets up")
    with httpx.Client(base_url=topology.lb_url, timeout=5) as c:
        for sid in (f"prom-{i}" for i in range(8)):
            body = {
                "session_id": sid,
                "timestamp": 1.0,
                "vehicles": [{"id": 1, "x": 0.0, "y": 0.0}],
            }
            assert (
                c.post("/v1/predict", json=body, headers={"X-Session-Id": sid}).status_code == 200
            )
    expr = 'citf_request_duration_seconds_bucket{route="/v1/predict",le="+Inf"}'
    instances = {f"127.0.0.1:{r.port}" for r in topology.replicas}

    def histogram_scraped() -> bool:
        series = query(expr)
        return {s["metric"]["instance"] for s in series if float(s["value"][1]) > 0} == instances

    wait_until(histogram_scraped, 20, "the latency histogram of both replicas scraped")
    assert len(query('citf_request_duration_seconds_bucket{route="/v1/predict"}')) >= 2 * 12


def test_dashboard_names_only_exported_metrics(topology: Topology) -> None:
    dashboard = json.loads((DOCKER / "grafana" / "dashboards" / "citf.json").read_text())
    exprs = [t["expr"] for p in dashboard["panels"] for t in p["targets"]]
    exported = set(re.findall(r"^(citf_\w+?)(?:\{| )", httpx.get(
        f"{topology.replicas[0].url}/metrics", timeout=5).text, re.M))  # fmt: skip
    assert len(exprs) >= 10
    wanted = {"citf_requests_total", "citf_request_duration_seconds_bucket",
              "citf_inference_seconds_bucket", "citf_feature_update_seconds_bucket",
              "citf_batch_size_bucket", "citf_queue_depth", "citf_active_sessions"}  # fmt: skip
    named = {m for e in exprs for m in re.findall(r"\bcitf_\w+", e)}
    assert wanted <= named
    assert named <= exported, named - exported
    for e in exprs:
        assert named & set(re.findall(r"\bcitf_\w+", e)) or e.startswith("up{"), e
        r = httpx.get(f"{topology.prometheus_url}/api/v1/query",
                      params={"query": e.replace("$__rate_interval", "1m")}, timeout=5)  # fmt: skip
        assert r.json()["status"] == "success", (e, r.text)


def test_nginx_refuses_header_lines_over_its_buffers(topology: Topology) -> None:
    with httpx.Client(base_url=topology.lb_url, timeout=5) as c:
        big = c.get("/v1/model", headers={"X-Big": "a" * 9000})  # one line over 8 KiB
        assert big.status_code == 400 and "X-Replica" not in big.headers
        long_line = c.get("/v1/model", params={"q": "a" * 9000})
        assert long_line.status_code == 414 and "X-Replica" not in long_line.headers
        assert c.get("/v1/model", headers={"X-Fine": "a" * 4000}).status_code == 200


def test_nginx_rate_limits_a_burst_of_one_session_with_429(topology: Topology) -> None:
    def post(_: int) -> httpx.Response:
        # malformed JSON: the replica answers 422 at once, so the burst is nginx's to judge
        return client.post("/v1/predict", content=b"{", headers=headers)

    headers = {"X-Session-Id": "burst", "content-type": "application/json"}
    with httpx.Client(base_url=topology.lb_url, timeout=10) as client:
        with ThreadPoolExecutor(8) as pool:
            answers = list(pool.map(post, range(400)))
        statuses = Counter(r.status_code for r in answers)
        assert statuses[429] > 0 and statuses[422] >= 50, statuses
        assert set(statuses) <= {422, 429}, statuses
        limited = next(r for r in answers if r.status_code == 429)
        assert limited.json()["error"]["field"] == "request"
        assert limited.headers["Retry-After"] == "1" and "X-Replica" not in limited.headers
        time.sleep(1.5)  # the zones drain at their rate
        assert post(0).status_code == 422


def test_nginx_rate_limits_new_streams_and_keeps_open_ones(topology: Topology) -> None:
    url = topology.lb_url.replace("http", "ws") + "/v1/stream?session_id=ws-burst"
    opened: list[ClientConnection] = []
    refused = 0
    with ExitStack() as streams:
        for _ in range(60):
            try:
                opened.append(streams.enter_context(connect(url, open_timeout=5)))
            except InvalidStatus as exc:
                assert exc.response.status_code == 429
                refused += 1
        assert refused > 0 and len(opened) >= 20
        body = {"session_id": "ws-burst", "timestamp": 1.0, "vehicles": []}
        opened[0].send(json.dumps(body))
        assert "objects" in json.loads(opened[0].recv(timeout=5))
    time.sleep(2.5)  # the zone drains at its rate


def test_nginx_gzips_json_answers(topology: Topology) -> None:
    r = httpx.get(f"{topology.lb_url}/v1/model", headers={"Accept-Encoding": "gzip"}, timeout=5)
    assert r.status_code == 200 and r.headers["Content-Encoding"] == "gzip"
    assert r.json()["manifest"]["history_steps"] == 16
    plain = httpx.get(f"{topology.lb_url}/v1/model", headers={"Accept-Encoding": "identity"})
    assert "Content-Encoding" not in plain.headers


def test_a_dead_replica_loses_only_its_own_sessions_which_resume_on_the_survivor(
    topology: Topology, recording: Recording
) -> None:
    where = landing(topology.lb_url, [f"fail-{i}" for i in range(30)])
    victim, survivor = "citf-a", "citf-b"
    ids = [s for s in where if where[s] == victim][:3] + [s for s in where if where[s] == survivor][
        :3
    ]
    assert len(ids) == 6

    reached: dict[str, float] = {}

    def kill_once_every_session_has_its_history(session_id: str, record: RequestRecord) -> None:
        # once every session has been answered at t >= 3 s of the recording (its 3 s of
        # history), however far the load lets the replay lag behind the wall clock (a
        # wall-clock kill came at t = 2.8 s once, under the full suite)
        before = len(reached) == len(ids) and min(reached.values()) >= 3.0
        reached[session_id] = max(reached.get(session_id, 0.0), record.t_s)
        if not before and len(reached) == len(ids) and min(reached.values()) >= 3.0:
            topology.replica(victim).proc.kill()

    result = asyncio.run(
        _replay(topology, recording, ids, "http", 9.0, kill_once_every_session_has_its_history)
    )
    for s in result.sessions:
        statuses = [r.status for r in s.requests]
        assert len(s.requests) == len(PLANS_SCENES[s.session_id]), "a snapshot was skipped"
        if where[s.session_id] == survivor:
            assert statuses == [200] * len(statuses), s.session_id
            assert {r.replica for r in s.requests} == {survivor}
            assert s.resumes == 0 and s.probes == 0
            continue
        errors = [st for st in statuses if st != 200]
        # 502 from nginx, or no answer at all (None, a transport error: seen once with the
        # cores overloaded; the client takes it for a lost replica, as it takes a 502),
        # but only until the session has resumed on the survivor
        assert set(errors) <= {502, None}, errors
        first_resumed = next((i for i, r in enumerate(s.requests) if r.resumed), len(statuses))
        assert None not in statuses[first_resumed:], statuses
        assert errors or s.lost or s.recreated, f"{s.session_id}: the loss went unnoticed"
        assert s.resumes >= 1, s.session_id
        after = [r for r in s.requests if r.resumed]
        assert after and after[0].status == 200 and after[0].replica == survivor
        assert after[0].predicted == len(recording.vehicles(recording.scenes()[0]))
        assert s.requests[-1].status == 200 and s.requests[-1].replica == survivor
        assert s.requests[-1].predicted > 0
    dead = [s for s in result.sessions if where[s.session_id] == victim]
    assert any(502 in [r.status for r in s.requests] for s in dead)
    assert any(s.lost for s in dead)


SPEED = 3.0
PLANS_SCENES: dict[str, list] = {}


async def _replay(
    topology: Topology,
    recording: Recording,
    ids: list[str],
    transport: str,
    duration_s: float,
    on_request: Callable[[str, RequestRecord], None] | None = None,
) -> ReplayResult:
    plans = [SessionPlan(sid, recording, recording.scenes(5.0, 0.0, duration_s)) for sid in ids]
    PLANS_SCENES.update({p.session_id: p.scenes for p in plans})
    config = ReplayConfig(topology.lb_url, transport, speed=SPEED, rate_hz=5.0)  # type: ignore[arg-type]
    return await run_replay(plans, config, on_request)


def replay(
    topology: Topology, recording: Recording, ids: list[str], transport: str, duration_s: float
) -> ReplayResult:
    return asyncio.run(_replay(topology, recording, ids, transport, duration_s))
