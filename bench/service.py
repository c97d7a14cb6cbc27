"""End-to-end latency of POST /v1/predict against a real ``citf serve`` (uvicorn) process.

    .venv/bin/python bench/service.py [--model DIR] [--sessions 1 4 16] [--seconds 6]
                                      [--parts 1 2] [--clients raw httpx]
                                      [--reads timing whole]
                                      [--runtimes torchscript onnx] [--threads 1 2]

Each session streams a 30-vehicle scene at 10 Hz (paced, 3 s warm-up so every vehicle has
a full history, then ``--seconds`` measured); all 30 are predicted each time. Prints
p50/p90/p99 of the client-side latency and of the server's feature and model times from
the same requests (``timing`` of the response) as a markdown table, once per
``CITF_INFERENCE_PARTS`` value, ``CITF_TORCH_THREADS`` value (``--threads``: intra-op
threads, of each ONNX Runtime session under runtime onnx) and ``CITF_RUNTIME`` (a fresh
server each; 1 = each batch in one piece is the reference; a runtime the export lacks is
skipped). Of each answer the
client reads only the ``timing`` at its end, outside the timed span (the first measured
answer of each session is parsed whole and checked);
``--reads whole`` parses every answer, the reference for what parsing costs a client
that shares the server's cores.

The client runs on the same two cores as the server, so what it costs is taken from the
server: ``raw`` is a minimal HTTP/1.1 keep-alive client on asyncio streams (one
connection per session), ``httpx`` the AsyncClient, which takes more of the shared
cores (e2e minus the server's own ``total_ms``). Each given client gets its own rows.
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from pathlib import Path

import httpx
import numpy as np
import orjson
from _server import N_VEHICLES, serve, snapshot  # bench/ is on sys.path when run as a script

HZ, WARMUP_S = 10.0, 3.1


Post = Callable[[bytes], Awaitable[bytes]]


class RefusedError(Exception):
    """The server refused the request (503, admission control): counted, not timed."""


class RawConnection:
    """POST /v1/predict over one keep-alive HTTP/1.1 connection (content-length answers)."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer = reader, writer

    async def post(self, body: bytes) -> bytes:
        head = b"POST /v1/predict HTTP/1.1\r\nhost: bench\r\ncontent-type: application/json\r\n"
        self.writer.write(head + b"content-length: %d\r\n\r\n" % len(body) + body)
        status, *lines = (await self.reader.readuntil(b"\r\n\r\n")).split(b"\r\n")
        length = next(int(v) for k, _, v in (x.partition(b":") for x in lines)
                      if k.lower() == b"content-length")  # fmt: skip
        content = await self.reader.readexactly(length)
        if status.startswith(b"HTTP/1.1 503"):
            raise RefusedError
        if not status.startswith(b"HTTP/1.1 200"):
            raise RuntimeError(f"server answered {status!r}")
        return content


async def run_session(post: Post, sid: str, seconds: float, out: list, whole: bool) -> None:
    start = time.perf_counter()
    n_warm, n_total = round(WARMUP_S * HZ), round((WARMUP_S + seconds) * HZ)
    checked = False  # the session's first measured answer is parsed whole and checked
    for f in range(n_total):
        await asyncio.sleep(max(0.0, start + f / HZ - time.perf_counter()))
        body = orjson.dumps(snapshot(sid, f / HZ))
        sent = time.perf_counter()
        try:
            content = await post(body)
        except RefusedError:
            if f >= n_warm:
                out.append((1e3 * (time.perf_counter() - sent), np.nan, np.nan, 1.0))
            continue
        latency = time.perf_counter() - sent
        if f >= n_warm:
            if whole:  # the reference: what the client spent before
                timing = orjson.loads(content)["timing"]
            else:
                timing = response_timing(content, check=not checked)
                checked = True
            out.append((1e3 * latency, timing["features_ms"], timing["inference_ms"], 0.0))


def response_timing(content: bytes, check: bool = False) -> dict:
    """The ``timing`` of a /v1/predict answer, read from its end (the server writes it
    last): parsing the whole answer would cost the client CPU that it shares with the
    server on every request. ``check`` parses it all and compares."""
    timing = orjson.loads(content[content.rindex(b'"timing":') + 9 : -1])
    if check:
        whole = orjson.loads(content)
        if whole["timing"] != timing or len(whole["objects"]) != N_VEHICLES:
            raise RuntimeError("unexpected answer: " + content[:200].decode(errors="replace"))
    return timing


async def measure(port: int, sessions: int, seconds: float, client: str, whole: bool) -> np.ndarray:
    out: list = []
    sids = [f"{client}-{'whole' if whole else 'timing'}-{sessions}-{i}" for i in range(sessions)]
    if client == "raw":
        conns = [RawConnection(*await asyncio.open_connection("127.0.0.1", port)) for _ in sids]
        try:
            pairs = zip(conns, sids, strict=True)
            await asyncio.gather(*(run_session(c.post, s, seconds, out, whole) for c, s in pairs))
        finally:
            for c in conns:
                c.writer.close()
        return np.array(out)
    limits = httpx.Limits(max_connections=sessions + 2)
    url = f"http://127.0.0.1:{port}"
    async with httpx.AsyncClient(base_url=url, timeout=30, limits=limits) as c:

        async def post(body: bytes) -> bytes:
            headers = {"content-type": "application/json"}
            r = await c.post("/v1/predict", content=body, headers=headers)
            if r.status_code == 503:
                raise RefusedError
            return r.raise_for_status().content

        await asyncio.gather(*(run_session(post, s, seconds, out, whole) for s in sids))
    return np.array(out)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--model", type=Path, default=Path("models/citf-default"))
    p.add_argument("--sessions", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--parts", type=int, nargs="+", default=[1, 2], help="CITF_INFERENCE_PARTS")
    p.add_argument("--clients", nargs="+", default=["raw", "httpx"], choices=["raw", "httpx"])
    p.add_argument(
        "--reads", nargs="+", default=["timing"], choices=["timing", "whole"],
        help="what the client parses of each answer (whole: the reference, as before)",
    )  # fmt: skip
    p.add_argument(
        "--runtimes", nargs="+", default=["torchscript"], choices=["torchscript", "onnx"],
        help="CITF_RUNTIME: onnx needs the export's model.onnx",
    )  # fmt: skip
    p.add_argument("--threads", type=int, nargs="+", default=[1], help="CITF_TORCH_THREADS")
    args = p.parse_args()
    model = args.model
    if not (model / "manifest.json").is_file():
        model = Path(tempfile.mkdtemp()) / "citf-untrained"
        subprocess.run(
            [sys.executable, "-m", "citf_cli", "export", "--untrained", "--out", str(model)],
            check=True,
        )
        print(f"{args.model} absent: benchmarking an untrained export (same architecture)")
    print("| runtime | threads | client | reads | parts | sessions | requests | refused (503) "
          "| e2e p50 / p90 / p99 ms "
          "| e2e p50 ms at ticks / between | features p50 / p99 ms "
          "| model p50 / p99 ms (requests that ran it) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    onnx = (model / "model.onnx").is_file()
    for parts in args.parts:
        for threads in args.threads:
            for runtime in args.runtimes:
                if runtime == "onnx" and not onnx:
                    print(f"{model} has no model.onnx: runtime onnx skipped")
                    continue
                config = (parts, threads, runtime)
                bench_server(model, config, args.sessions, args.seconds, args.clients, args.reads)


def bench_server(
    model: Path,
    config: tuple[int, int, str],
    sessions: list[int],
    seconds: float,
    clients: list[str],
    reads: list[str],
) -> None:
    """One fresh server with ``config`` = (CITF_INFERENCE_PARTS, CITF_TORCH_THREADS,
    CITF_RUNTIME); a row per client, way of reading the answers and session count."""
    parts, threads, runtime = config
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = serve(
        model, port, inference_parts=str(parts), torch_threads=str(threads), runtime=runtime
    )
    try:
        for client in clients:
            for read in reads:
                for n in sessions:
                    rows = asyncio.run(measure(port, n, seconds, client, read == "whole"))
                    head = f"| {runtime} | {threads} | {client} | {read} | {parts} | {n} | "
                    print(head + _row(rows), flush=True)
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def _row(rows: np.ndarray) -> str:
    """requests | refused | e2e p50 / p90 / p99 | e2e p50 ticks / between | features p50 /
    p99 | model p50 / p99 |, the times over the answered requests"""
    refused = int(rows[:, 3].sum())
    r = rows[rows[:, 3] == 0]
    if not len(r):
        return f"{len(rows)} | {refused} | - | - | - | - |"
    e2e, feat = (np.percentile(r[:, i], [50, 90, 99]) for i in range(2))
    ran = r[:, 2] > 0  # the requests that ran the model (the others reused it between ticks)
    inf = np.percentile(r[ran, 2], [50, 90, 99]) if ran.any() else np.zeros(3)
    split = [f"{np.median(r[sel, 0]):.1f}" if sel.any() else "-" for sel in (ran, ~ran)]
    return (
        f"{len(rows)} | {refused} | {e2e[0]:.1f} / {e2e[1]:.1f} / {e2e[2]:.1f} | "
        f"{split[0]} / {split[1]} | "
        f"{feat[0]:.1f} / {feat[2]:.1f} | {inf[0]:.1f} / {inf[2]:.1f} |"
    )


if __name__ == "__main__":
    main()
