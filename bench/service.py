"""End-to-end latency of POST /v1/predict against a real ``citf serve`` (uvicorn) process.

    .venv/bin/python bench/service.py [--model DIR] [--sessions 1 4 16] [--seconds 6]
                                      [--parts 1 2] [--clients raw httpx]
                                      [--reads timing whole]
                                      [--runtimes torchscript onnx] [--threads 1 2]
                                      [--phases aligned spread] [--replicas 1 2]
                                      [--max-paths all 3 1]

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

``--phases spread`` starts session i of n i/n of a period after the first, as independent AV
stacks would; ``aligned`` (the default) sends every session's snapshot at the same moment,
the worst case. ``--replicas N`` (N > 1) runs N servers behind Debian's nginx with
docker/nginx's configuration (sessions hashed to replicas by ``X-Session-Id``, as deployed),
the client sending to nginx. ``--max-paths K`` asks for each object's K most probable
paths (``all``: every path, the default), which the server renders fewer of.

The client runs on the same two cores as the server, so what it costs is taken from the
server: ``raw`` is a minimal HTTP/1.1 keep-alive client on asyncio streams (one
connection per session), ``httpx`` the AsyncClient, which takes more of the shared
cores (e2e minus the server's own ``total_ms``). Each given client gets its own rows.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import itertools
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import numpy as np
import orjson
from _server import N_VEHICLES, paths_arg, serve, snapshot  # bench/ is on sys.path

HZ, WARMUP_S = 10.0, 3.1


Post = Callable[[bytes], Awaitable[bytes]]


class RefusedError(Exception):
    """The server refused the request (503, admission control): counted, not timed."""


class RawConnection:
    """POST /v1/predict over one keep-alive HTTP/1.1 connection (content-length answers)."""

    def __init__(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, session_id: str
    ) -> None:
        self.reader, self.writer = reader, writer
        self.head = (
            b"POST /v1/predict HTTP/1.1\r\nhost: bench\r\ncontent-type: application/json\r\n"
            b"x-session-id: %s\r\n" % session_id.encode()  # nginx routes by it
        )

    async def post(self, body: bytes) -> bytes:
        head = self.head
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


async def run_session(
    post: Post,
    sid: str,
    seconds: float,
    out: list,
    whole: bool,
    phase_s: float = 0.0,
    options: dict | None = None,
) -> None:
    """Stream the scene at 10 Hz; ``options``: extra request fields (``max_paths``)."""
    start = time.perf_counter() + phase_s
    n_warm, n_total = round(WARMUP_S * HZ), round((WARMUP_S + seconds) * HZ)
    checked = False  # the session's first measured answer is parsed whole and checked
    for f in range(n_total):
        await asyncio.sleep(max(0.0, start + f / HZ - time.perf_counter()))
        body = orjson.dumps({**snapshot(sid, f / HZ), **(options or {})})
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


async def measure(
    port: int,
    sessions: int,
    seconds: float,
    client: str,
    whole: bool,
    spread: bool,
    max_paths: int | None = None,
) -> np.ndarray:
    out: list = []
    options = {} if max_paths is None else {"max_paths": max_paths}
    kind = f"{client}-{'whole' if whole else 'timing'}-{'spread' if spread else 'aligned'}"
    kind += f"-{max_paths or 'all'}-{time.monotonic_ns()}"  # a fresh session each cell
    sids = [f"{kind}-{sessions}-{i}" for i in range(sessions)]
    phases = [i / (sessions * HZ) if spread else 0.0 for i in range(sessions)]
    if client == "raw":
        conns = [RawConnection(*await asyncio.open_connection("127.0.0.1", port), s) for s in sids]
        try:
            runs = zip(conns, sids, phases, strict=True)
            await asyncio.gather(
                *(run_session(rc.post, s, seconds, out, whole, ph, options) for rc, s, ph in runs)
            )
        finally:
            for rc in conns:
                rc.writer.close()
        return np.array(out)
    limits = httpx.Limits(max_connections=sessions + 2)
    url = f"http://127.0.0.1:{port}"
    async with httpx.AsyncClient(base_url=url, timeout=30, limits=limits) as c:

        def poster(sid: str) -> Post:
            headers = {"content-type": "application/json", "x-session-id": sid}

            async def post(body: bytes) -> bytes:
                r = await c.post("/v1/predict", content=body, headers=headers)
                if r.status_code == 503:
                    raise RefusedError
                return r.raise_for_status().content

            return post

        timed = zip(sids, phases, strict=True)
        await asyncio.gather(
            *(run_session(poster(s), s, seconds, out, whole, ph, options) for s, ph in timed)
        )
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
    p.add_argument("--phases", nargs="+", default=["aligned"], choices=["aligned", "spread"])
    p.add_argument("--replicas", type=int, nargs="+", default=[1], help="servers behind nginx")
    p.add_argument("--max-paths", type=paths_arg, nargs="+", default=[None])
    args = p.parse_args()
    model = args.model
    if not (model / "manifest.json").is_file():
        model = Path(tempfile.mkdtemp()) / "citf-untrained"
        subprocess.run(
            [sys.executable, "-m", "citf_cli", "export", "--untrained", "--out", str(model)],
            check=True,
        )
        print(f"{args.model} absent: benchmarking an untrained export (same architecture)")
    print("| replicas | runtime | threads | client | reads | paths | phases | parts | sessions "
          "| requests "
          "| refused (503) | e2e p50 / p90 / p99 ms "
          "| e2e p50 ms at ticks / between | features p50 / p99 ms "
          "| model p50 / p99 ms (requests that ran it) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    onnx = (model / "model.onnx").is_file()
    rows = Rows(args.sessions, args.seconds, args.clients, args.reads, args.phases, args.max_paths)
    for replicas in args.replicas:
        for parts in args.parts:
            for threads in args.threads:
                for runtime in args.runtimes:
                    if runtime == "onnx" and not onnx:
                        print(f"{model} has no model.onnx: runtime onnx skipped")
                        continue
                    bench_server(model, ServerConfig(parts, threads, runtime, replicas), rows)


@dataclass(frozen=True)
class ServerConfig:
    """CITF_INFERENCE_PARTS, CITF_TORCH_THREADS, CITF_RUNTIME of each of ``replicas``
    servers (behind nginx when more than one)."""

    parts: int
    threads: int
    runtime: str
    replicas: int


@dataclass(frozen=True)
class Rows:
    """What each server is measured with: a row per client, reads, paths, phases and
    sessions."""

    sessions: list[int]
    seconds: float
    clients: list[str]
    reads: list[str]
    phases: list[str]
    paths: list[int | None]


def bench_server(model: Path, config: ServerConfig, rows: Rows) -> None:
    """Fresh servers with ``config`` (behind a fresh nginx when more than one); the rows."""
    settings = {
        "inference_parts": str(config.parts),
        "torch_threads": str(config.threads),
        "runtime": config.runtime,
    }
    with contextlib.ExitStack() as stack:
        port = stack.enter_context(_servers(model, config.replicas, settings))
        for client in rows.clients:
            for read, k in itertools.product(rows.reads, rows.paths):
                for phases in rows.phases:
                    for n in rows.sessions:
                        spread = phases == "spread"
                        got = asyncio.run(
                            measure(port, n, rows.seconds, client, read == "whole", spread, k)
                        )
                        head = (
                            f"| {config.replicas} | {config.runtime} | {config.threads} | "
                            f"{client} | {read} | {k or 'all'} | {phases} | {config.parts} | "
                            f"{n} | "
                        )
                        print(head + _row(got), flush=True)


@contextlib.contextmanager
def _servers(model: Path, replicas: int, settings: dict[str, str]) -> Iterator[int]:
    """The port to send to: one ``citf serve``, or ``replicas`` of them behind nginx."""
    if replicas == 1:
        port = free_port()
        proc = serve(model, port, **settings)
        try:
            yield port
        finally:
            proc.terminate()
            proc.wait(timeout=20)
        return
    sys.path.append(str(Path(__file__).resolve().parents[1]))  # the tests' process helpers
    from tests.ops.servers import start_nginx, start_replica, stop, wait_ready

    tmp = Path(tempfile.mkdtemp(prefix="citf-bench-"))
    env = {f"CITF_{k.upper()}": v for k, v in settings.items()}
    procs = []
    try:
        started = [
            start_replica(model, f"citf-{i + 1}", tmp / f"replica-{i + 1}.log", **env)
            for i in range(replicas)
        ]
        procs = [r.proc for r in started]
        for r in started:
            wait_ready(r)
        port = free_port()
        procs.append(start_nginx(tmp / "nginx", port, [r.port for r in started]))
        yield port
    finally:
        for proc in procs:
            stop(proc)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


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
