"""A large legal request does not stall the server: its feature work runs off the event
loop, so health checks answer while it is computed (a real ``citf serve`` on 127.0.0.1)."""

from __future__ import annotations

import threading
import time

import httpx
import orjson

from tests.citf_cli.test_serve_limits import Server, server
from tests.service.conftest import model_dir

__all__ = ["model_dir", "server"]  # the fixtures: an exported model and a server on it


def _large_stateless_body(vehicles: int = 200, points: int = 160) -> bytes:
    """A stateless snapshot of ``vehicles`` with ``points`` history points each at 10 Hz."""
    t_now = points / 10
    cars = []
    for i in range(vehicles):
        lane, speed = i % 5, 20.0 + i % 5
        x0 = 15.0 * (i // 5)
        history = [{"t": k / 10, "x": x0 + speed * k / 10, "y": 3.6 * lane} for k in range(points)]
        cars.append({"id": i, "x": x0 + speed * t_now, "y": 3.6 * lane, "history": history})
    return orjson.dumps({"timestamp": t_now, "vehicles": cars})


def test_health_answers_while_a_large_request_is_computed(server: Server) -> None:
    body = _large_stateless_body()
    done: dict[str, float] = {}

    def post() -> None:
        start = time.monotonic()
        r = httpx.post(
            f"{server.url}/v1/predict",
            content=body,
            headers={"content-type": "application/json"},
            timeout=120,
        )
        assert r.status_code == 200, r.text
        done["seconds"] = time.monotonic() - start

    worker = threading.Thread(target=post)
    worker.start()
    time.sleep(0.3)  # the body is sent and parsed; the feature work has begun
    waits = []
    with httpx.Client(base_url=server.url, timeout=30) as client:
        while worker.is_alive():
            start = time.monotonic()
            assert client.get("/healthz").status_code == 200
            waits.append(time.monotonic() - start)
            time.sleep(0.05)
    worker.join()
    assert done["seconds"] > 1.0  # long enough for the check to mean something
    assert len(waits) >= 5 and max(waits) < 0.5 * done["seconds"]


def test_one_sessions_requests_run_in_order_and_leave_no_lock_behind() -> None:
    import asyncio

    from service.predictor import SessionLocks

    locks, order = SessionLocks(), []

    async def request(name: str, delay_s: float) -> None:
        async with locks.hold("s"):
            order.append(f"{name} in")
            await asyncio.sleep(delay_s)
            order.append(f"{name} out")

    async def run() -> None:
        await asyncio.gather(request("a", 0.05), request("b", 0.0))

    asyncio.run(run())
    assert order == ["a in", "a out", "b in", "b out"] and len(locks) == 0
