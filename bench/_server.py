"""Start a real ``citf serve`` process for the service benchmarks and wait until ready;
the benchmarks' scene and options."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import httpx

N_VEHICLES = 30  # the benchmarks' scene: 30 vehicles on 5 lanes


def snapshot(session_id: str, t: float) -> dict:
    """The benchmarks' 30-vehicle, 5-lane scene at time t (s), as a /v1/predict body."""
    lanes = 5
    return {
        "session_id": session_id,
        "timestamp": t,
        "vehicles": [
            {"id": i, "x": 12.0 * (i // lanes) + (22.0 + 0.3 * i) * t, "y": 3.6 * (i % lanes),
             "vx": 22.0 + 0.3 * i, "vy": 0.0}
            for i in range(N_VEHICLES)
        ],
    }  # fmt: skip


def paths_arg(text: str) -> int | None:
    """A ``--max-paths`` value: "all" (None) or a count >= 1."""
    if text == "all":
        return None
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"'all' or a count >= 1, not {text!r}")
    return int(text)


def serve(model: Path, port: int, **settings: str) -> subprocess.Popen:
    """``citf serve`` on 127.0.0.1:port with CITF_* settings (e.g. QUEUE_SIZE="16")."""
    env = {**os.environ, "CITF_LOG_LEVEL": "warning"}
    env.update({f"CITF_{k.upper()}": v for k, v in settings.items()})
    cmd = [sys.executable, "-m", "citf_cli", "serve", "--model", str(model), "--port", str(port)]
    proc = subprocess.Popen(cmd, env=env)
    for _ in range(600):
        try:
            if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.1)
    proc.terminate()
    raise SystemExit("server did not become ready")
