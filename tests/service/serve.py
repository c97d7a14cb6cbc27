"""A real ``citf serve`` process on a free loopback port, for the tests that need uvicorn."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def running_server(model_dir: Path, *args: str, **env: str) -> Iterator[int]:
    """``citf serve --model model_dir ARGS`` (one torch thread, warnings only, ``env``
    added); yields its port once /readyz answers, stops it afterwards."""
    port = free_port()
    full_env = {**os.environ, "CITF_TORCH_THREADS": "1", "CITF_LOG_LEVEL": "warning", **env}
    cmd = [sys.executable, "-m", "citf_cli", "serve", "--model", str(model_dir),
           "--port", str(port), *args]  # fmt: skip
    proc = subprocess.Popen(cmd, env=full_env, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(300):
            try:
                if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if proc.poll() is not None:
                pytest.fail(f"server exited: {proc.stderr.read() if proc.stderr else ''}")
            time.sleep(0.1)
        yield port
    finally:
        proc.terminate()
        proc.wait(timeout=20)
