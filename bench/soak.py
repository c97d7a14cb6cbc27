"""Soak: a real ``citf serve`` under steady traffic for minutes, one table row per minute.

    .venv/bin/python bench/soak.py [--model DIR] [--minutes 10] [--sessions 8] [--churn 0.05]

Each of ``--sessions`` clients streams a 30-vehicle scene at 10 Hz over its own keep-alive
connection (bench/service.py's scene and client). With probability ``--churn`` per
snapshot a client ends its session (DELETE) and starts a new id, so the store keeps
creating and evicting sessions as a fleet of AV stacks would. Every 20th snapshot of a
session is malformed (a vehicle without coordinates) and must be answered 422 without
touching the session. Per minute: requests, good ones answered 200, malformed ones
answered 422 of those sent, 503s (admission), anything else (a malformed one answered 200
included), client-side p50/p99 of the good requests, the server's resident memory (VmRSS
from /proc) and its session count.
Not in CI: it runs for minutes; the table goes to docs/performance.md.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import socket
import time
from pathlib import Path

import httpx
import numpy as np
import orjson
from _server import serve, snapshot  # bench/ is on sys.path when run as a script

HZ = 10.0
BAD_EVERY = 20


class Connection:
    """One keep-alive HTTP/1.1 connection: POST /v1/predict and DELETE a session."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer = reader, writer

    async def request(self, method: str, path: str, body: bytes = b"") -> int:
        head = f"{method} {path} HTTP/1.1\r\nhost: soak\r\ncontent-type: application/json\r\n"
        self.writer.write(head.encode() + b"content-length: %d\r\n\r\n" % len(body) + body)
        status, *lines = (await self.reader.readuntil(b"\r\n\r\n")).split(b"\r\n")
        length = next((int(v) for k, _, v in (x.partition(b":") for x in lines)
                       if k.lower() == b"content-length"), 0)  # fmt: skip
        await self.reader.readexactly(length)
        return int(status.split()[1])


async def client(port: int, index: int, stop_at: float, churn: float, log: list) -> None:
    """Stream until ``stop_at``; log (time, status, latency_ms, malformed) per request."""
    conn = Connection(*await asyncio.open_connection("127.0.0.1", port))
    rng = random.Random(index)
    generation, frame, start = 0, 0, time.perf_counter()
    while time.perf_counter() < stop_at:
        await asyncio.sleep(max(0.0, start + frame / HZ - time.perf_counter()))
        sid = f"soak-{index}-{generation}"
        body = snapshot(sid, frame / HZ)
        bad = frame % BAD_EVERY == BAD_EVERY - 1
        if bad:
            del body["vehicles"][0]["x"]
        sent = time.perf_counter()
        status = await conn.request("POST", "/v1/predict", orjson.dumps(body))
        log.append((sent, status, 1e3 * (time.perf_counter() - sent), bad))
        frame += 1
        if rng.random() < churn:
            status = await conn.request("DELETE", f"/v1/sessions/{sid}")
            log.append((time.perf_counter(), status, 0.0, False))
            generation, frame, start = generation + 1, 0, time.perf_counter()
    conn.writer.close()


def rss_mib(pid: int) -> float:
    """Resident memory of process ``pid`` (MiB), from /proc."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


async def sample(port: int, pid: int, stop_at: float, samples: list) -> None:
    """Once a minute (and at the start): (time, RSS MiB, sessions in the store)."""
    async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{port}", timeout=10) as c:
        while True:
            text = (await c.get("/metrics")).text
            line = next((x for x in text.splitlines() if x.startswith("citf_active_sessions ")), "")
            sessions = float(line.split()[-1]) if line else float("nan")
            samples.append((time.perf_counter(), rss_mib(pid), sessions))
            if time.perf_counter() >= stop_at:
                return
            await asyncio.sleep(min(60.0, max(0.0, stop_at - time.perf_counter())))


def table(log: list, samples: list, start: float, minutes: int) -> str:
    head = (
        "| minute | requests | 200 | 422 of malformed | 503 | other | p50 ms | p99 ms | RSS MiB |"
    )
    rows = [head + " sessions |", "|---|---|---|---|---|---|---|---|---|---|"]
    arr = np.array(log)
    for m in range(minutes):
        part = arr[(arr[:, 0] >= start + 60 * m) & (arr[:, 0] < start + 60 * (m + 1))]
        posts = part[part[:, 2] > 0]
        ok = posts[(posts[:, 1] == 200) & (posts[:, 3] == 0)]
        bad = posts[posts[:, 3] == 1]
        rss, sessions = next(((r, s) for t, r, s in samples if t >= start + 60 * (m + 1) - 1),
                             samples[-1][1:])  # fmt: skip
        p50, p99 = np.percentile(ok[:, 2], [50, 99]) if len(ok) else (np.nan, np.nan)
        refused, busy = int((bad[:, 1] == 422).sum()), int((posts[:, 1] == 503).sum())
        other = len(posts) - len(ok) - refused - busy
        rows.append(
            f"| {m + 1} | {len(posts)} | {len(ok)} | {refused} / {len(bad)} | {busy} | {other} | "
            f"{p50:.1f} | {p99:.1f} | {rss:.0f} | {sessions:.0f} |"
        )
    return "\n".join(rows)


async def run(args: argparse.Namespace) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = serve(args.model, port)
    try:
        log: list = []
        samples: list = []
        start = time.perf_counter()
        stop_at = start + 60 * args.minutes
        await asyncio.gather(
            sample(port, proc.pid, stop_at, samples),
            *(client(port, i, stop_at, args.churn, log) for i in range(args.sessions)),
        )
        print(f"start: RSS {samples[0][1]:.0f} MiB")
        print(table(log, samples, start, args.minutes))
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--model", type=Path, default=Path("models/citf-default"))
    p.add_argument("--minutes", type=int, default=10)
    p.add_argument("--sessions", type=int, default=8)
    p.add_argument("--churn", type=float, default=0.05, help="P(new session) per snapshot")
    asyncio.run(run(p.parse_args()))


if __name__ == "__main__":
    main()
