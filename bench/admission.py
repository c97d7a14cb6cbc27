"""Admission under overload: a real ``citf serve`` offered several times what it serves.

    .venv/bin/python bench/admission.py [--model DIR] [--sessions 40] [--vehicles 10]
                                        [--seconds 10] [--deadlines-ms 200 60000]

Each session is resumed from 3.2 s of history (all before the load starts), then sends
a snapshot every 0.2 s of its own time (each one a new 5 Hz tick, so each needs a forward
pass), paced at 5 Hz and never more than one in flight; an answer later than 0.2 s
makes the next snapshot go at once; after a 503 the session waits out the service's
Retry-After (1 s), as a client should. Reported per deadline (``CITF_DEADLINE_MS``; a
deadline of minutes is admission off, only the queue bound left): answers by status,
the server-side latency of the admitted (``timing.total_ms``: from the session step to
the rendered answer) and their model pass (``inference_ms``), and the round trip of
/healthz polled every 50 ms by a separate process meanwhile. A fresh server per
deadline; the load comes from one raw HTTP/1.1 connection per session.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from _server import serve  # bench/ is on sys.path when run as a script

HISTORY_S, DT_S, LANES, RETRY_AFTER_S = 3.2, 0.2, 5, 1.0
BARRIER: asyncio.Barrier  # every session resumed before the load starts
PROBE = """
import http.client, json, sys, time
conn, out = http.client.HTTPConnection("127.0.0.1", int(sys.argv[1])), []
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    t = time.perf_counter(); conn.request("GET", "/healthz"); conn.getresponse().read()
    out.append(time.perf_counter() - t); time.sleep(0.05)
print(json.dumps(out))
"""


def snapshot(session: str, vehicles: int, t: float, history: bool = False) -> bytes:
    """``vehicles`` in five lanes at 22-28 m/s at time t (with 3.2 s of 10 Hz history)."""
    cars: list[dict[str, Any]] = []
    for i in range(vehicles):
        x0, y, v = 12.0 * (i // LANES), 3.6 * (i % LANES), 22.0 + 1.5 * (i % LANES)
        car: dict[str, Any] = {"id": i, "x": x0 + v * t, "y": y}
        if history:
            times = [t - HISTORY_S + k / 10 for k in range(round(10 * HISTORY_S))]
            car["history"] = [{"t": tk, "x": x0 + v * tk, "y": y} for tk in times]
        cars.append(car)
    return orjson.dumps({"session_id": session, "timestamp": t, "vehicles": cars})


class Connection:
    """POST /v1/predict over one keep-alive HTTP/1.1 connection: a minimal client, so that
    the load generator, which shares the cores, can offer several times the capacity."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer = reader, writer

    async def post(self, body: bytes) -> tuple[int, dict[str, Any]]:
        head = b"POST /v1/predict HTTP/1.1\r\nhost: bench\r\ncontent-type: application/json\r\n"
        self.writer.write(head + b"content-length: %d\r\n\r\n" % len(body) + body)
        status, *lines = (await self.reader.readuntil(b"\r\n\r\n")).split(b"\r\n")
        length = next(int(v) for k, _, v in (x.partition(b":") for x in lines)
                      if k.lower() == b"content-length")  # fmt: skip
        return int(status.split()[1]), orjson.loads(await self.reader.readexactly(length))


async def run_session(port: int, name: str, vehicles: int, seconds: float) -> list[Any]:
    conn = Connection(*await asyncio.open_connection("127.0.0.1", port))
    resume = snapshot(name, vehicles, HISTORY_S, history=True)
    while (await conn.post(resume))[0] == 503:  # not part of the load: retried until in
        await asyncio.sleep(0.05)
    conn.writer.close()
    await BARRIER.wait()
    conn = Connection(*await asyncio.open_connection("127.0.0.1", port))  # a fresh one
    out, start = [], time.monotonic()
    for k in range(1, round(seconds / DT_S) + 1):
        await asyncio.sleep(max(0.0, start + k * DT_S - time.monotonic()))
        status, answer = await conn.post(snapshot(name, vehicles, HISTORY_S + k * DT_S))
        out.append((status, answer))
        if status == 503:
            await asyncio.sleep(RETRY_AFTER_S)
        if time.monotonic() > start + seconds:
            break
    conn.writer.close()
    return out


async def offer(port: int, sessions: int, vehicles: int, seconds: float) -> list[Any]:
    global BARRIER
    BARRIER = asyncio.Barrier(sessions)
    runs = [run_session(port, f"adm-{i}", vehicles, seconds) for i in range(sessions)]
    return [a for one in await asyncio.gather(*runs) for a in one]


def cell(model: Path, deadline_ms: float, args: argparse.Namespace) -> str:
    with __import__("socket").socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = serve(model, port, deadline_ms=f"{deadline_ms:g}", max_sessions="1024")
    try:
        probe = subprocess.Popen([sys.executable, "-c", PROBE, str(port), str(args.seconds)],
                                 stdout=subprocess.PIPE)  # fmt: skip
        answers = asyncio.run(offer(port, args.sessions, args.vehicles, args.seconds))
        health_ms = 1e3 * np.array(json.loads(probe.communicate(timeout=120)[0]))
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    ok = [a for status, a in answers if status == 200]
    total = np.array([a["timing"]["total_ms"] for a in ok])
    model_ms = np.array([a["timing"]["inference_ms"] for a in ok])
    shed = sum(status == 503 for status, _ in answers)
    p = np.percentile
    return (f"| {deadline_ms:g} | {len(answers) / args.seconds:.0f} | {len(ok) / args.seconds:.0f} "
            f"| {len(ok)} | {shed} | {len(answers) - len(ok) - shed} "
            f"| {p(total, 50):.0f} / {p(total, 99):.0f} / {total.max():.0f} "
            f"| {p(model_ms, 50):.0f} / {p(model_ms, 99):.0f} "
            f"| {p(health_ms, 50):.1f} / {p(health_ms, 95):.1f} / {health_ms.max():.1f} "
            "|")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--model", type=Path, default=Path("models/citf-default"))
    ap.add_argument("--sessions", type=int, default=40)
    ap.add_argument("--vehicles", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--deadlines-ms", type=float, nargs="+", default=[200.0, 60000.0])
    args = ap.parse_args()
    load = os.getloadavg()
    rows = [cell(args.model, d, args) for d in args.deadlines_ms]
    print(f"{args.sessions} sessions x {args.vehicles} vehicles at 5 Hz ({5 * args.sessions} "
          f"req/s offered at most), {args.seconds:g} s; load average before "
          f"{load[0]:.2f}, after {os.getloadavg()[0]:.2f}\n")  # fmt: skip
    print(
        "| deadline ms | answers/s | admitted/s | 200 | 503 | other | admitted server ms "
        "p50 / p99 / max | their model pass ms p50 / p99 | /healthz ms p50 / p95 / max |"
    )
    print("|---:|---:|---:|---:|---:|---:|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
