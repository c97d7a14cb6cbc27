"""Load on a real ``citf serve`` (uvicorn) process: sessions x rate x vehicles per scene.

    .venv/bin/python bench/load.py [--model DIR] [--sessions 1 8 32] [--rates 10 20]
                                   [--vehicles 10 40] [--seconds 3] [--queue-size 16]
                                   [--max-paths all 3 1]

Each cell streams synthetic highway scenes (vehicles in five lanes at constant speeds)
with the replay client of ``citf replay`` (``service.client``): first 3.2 s of history as
fast as the server takes them (every target is pending, no model work), then ``--seconds``
paced at ``--rate`` per session, every vehicle a target. Each session keeps one request in
flight, as an AV stack's loop would, so more sessions than ``CITF_QUEUE_SIZE`` can fill
the inference queue: the service must then answer 503 at once instead of queueing. A
session that falls behind stops after ``--seconds`` of wall time (achieved < offered).
``--max-paths`` asks for the K most probable paths of each object (``all``: every path),
which shrinks what the server renders and the client parses. The server's and this
client's CPU over the measured seconds are columns too (cores busy on average): on 2
cores the client competes with the server for them. Prints a markdown table and the
machine; without ``--model`` an untrained model is exported to a temporary directory (the
architecture, hence the cost, is the default model's).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import platform
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from _server import paths_arg, serve  # bench/ is on sys.path when run as a script

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from service.client import Recording, ReplayConfig, run_replay, summarize
from service.client.replay import SessionPlan

WARMUP_S, LANES = 3.2, 5


def highway(n_vehicles: int, seconds: float, rate_hz: float) -> Recording:
    """n vehicles in five lanes, 12 m apart, 22-28 m/s; ``seconds`` at ``rate_hz``."""
    t = np.round(np.arange(0.0, seconds + 1e-9, 1.0 / rate_hz), 6)
    ids = np.repeat(np.arange(1, n_vehicles + 1), len(t))
    tt = np.tile(t, n_vehicles)
    i = ids - 1
    v = 22.0 + 1.5 * (i % LANES)  # one speed per lane: nobody drives through anybody
    cols = {
        "x": 12.0 * (i // LANES) + v * tt, "y": 3.6 * (i % LANES), "vx": v,
        "vy": np.zeros_like(tt), "heading": np.zeros_like(tt),
        "length": np.full_like(tt, 4.5), "width": np.full_like(tt, 1.8),
    }  # fmt: skip
    return Recording(
        f"highway-{n_vehicles}", tt, ids, {k: np.asarray(c, float) for k, c in cols.items()}
    )


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def cell(
    url: str,
    server_pid: int,
    sessions: int,
    rate_hz: float,
    vehicles: int,
    seconds: float,
    max_paths: int | None = None,
) -> dict:
    rec = highway(vehicles, WARMUP_S + seconds, rate_hz)
    prefix = f"load-{sessions}-{rate_hz:g}-{vehicles}-{time.monotonic_ns()}"
    warm = [
        SessionPlan(f"{prefix}-{i}", rec, rec.scenes(None, 0.0, WARMUP_S)) for i in range(sessions)
    ]
    await run_replay(warm, ReplayConfig(url, speed=1e3, timeout_s=30.0))
    start = WARMUP_S + 1.0 / rate_hz - 1e-6
    plans = [SessionPlan(p.session_id, rec, rec.scenes(None, start, seconds)) for p in warm]
    config = ReplayConfig(url, speed=1.0, timeout_s=30.0, max_wall_s=seconds, max_paths=max_paths)
    server0, client0 = cpu_s(server_pid), time.process_time()
    result = await run_replay(plans, config)
    server_s, client_s = cpu_s(server_pid) - server0, time.process_time() - client0
    s = summarize(result)
    predicted = sum(r.predicted for x in result.sessions for r in x.requests)
    return {
        "sessions": sessions, "rate": rate_hz, "vehicles": vehicles,
        "paths": "all" if max_paths is None else max_paths,
        "offered": sessions * rate_hz, "achieved": s.achieved_rate_hz, "ok": s.ok,
        "shed": s.errors.get("503", 0),
        "other": sum(v for k, v in s.errors.items() if k != "503"),
        "targets_s": predicted / s.wall_s, "server_cores": server_s / result.wall_s,
        "client_cores": client_s / result.wall_s, **s.latency_ms,
    }  # fmt: skip


def machine() -> str:
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), platform.processor())  # fmt: skip
    py = platform.python_version()
    return f"{os.cpu_count()} vCPUs {cpu!r}, Python {py}, torch {torch.__version__}"


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--model", type=Path, default=None)
    ap.add_argument("--sessions", type=int, nargs="+", default=[1, 8, 32])
    ap.add_argument("--rates", type=float, nargs="+", default=[10.0, 20.0])
    ap.add_argument("--vehicles", type=int, nargs="+", default=[10, 40])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--queue-size", type=int, default=16)
    ap.add_argument("--max-paths", type=paths_arg, nargs="+", default=[None])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        model = args.model
        if model is None:
            model = Path(tmp) / "citf-untrained"
            export = [sys.executable, "-m", "citf_cli", "export", "--untrained", "--out"]
            subprocess.run([*export, str(model)], check=True, stdout=subprocess.DEVNULL)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        proc = serve(model, port, queue_size=str(args.queue_size), max_sessions="1024")
        url = f"http://127.0.0.1:{port}"
        load_before = os.getloadavg()
        rows = []
        try:
            for v in args.vehicles:
                for r in args.rates:
                    for n in args.sessions:
                        for k in args.max_paths:
                            rows.append(asyncio.run(cell(url, proc.pid, n, r, v, args.seconds, k)))
                            print(f"done {n} sessions x {r:g} Hz x {v} vehicles, "
                                  f"{k or 'all'} paths", file=sys.stderr)  # fmt: skip
        finally:
            proc.terminate()
            proc.wait(timeout=20)
        load_after = os.getloadavg()
    print(f"Machine: {machine()}; load average (1, 5, 15 min) {load_before[0]:.2f}, "
          f"{load_before[1]:.2f}, {load_before[2]:.2f} before and {load_after[0]:.2f}, "
          f"{load_after[1]:.2f}, {load_after[2]:.2f} after; CITF_QUEUE_SIZE={args.queue_size}, "
          f"{args.seconds:g} s measured per cell.\n")  # fmt: skip
    print("| sessions | Hz/session | vehicles | paths | offered req/s | achieved req/s | ok | 503 "
          "| other errors | p50 ms | p90 ms | p99 ms | max ms | targets/s | server cores "
          "| client cores |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for x in rows:
        cols = [x["sessions"], f"{x['rate']:g}", x["vehicles"], x["paths"], f"{x['offered']:.0f}",
                f"{x['achieved']:.1f}", x["ok"], x["shed"], x["other"]]  # fmt: skip
        cols += ["-" if x[k] is None else f"{x[k]:.1f}" for k in ("p50", "p90", "p99", "max")]
        cols += [f"{x['targets_s']:.0f}", f"{x['server_cores']:.2f}", f"{x['client_cores']:.2f}"]
        print("| " + " | ".join(str(c) for c in cols) + " |")


if __name__ == "__main__":
    main()
