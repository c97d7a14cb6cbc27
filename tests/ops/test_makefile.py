"""``make run``: the bind address comes from HOST and PORT, 127.0.0.1:8000 by default."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _serve_line(*overrides: str) -> str:
    # -n prints the recipe without running it (nor the setup it depends on); HOST and PORT
    # of the caller's environment would override the defaults.
    env = {k: v for k, v in os.environ.items() if k not in ("HOST", "PORT")}
    out = subprocess.run(
        ["make", "-s", "-n", "-C", str(ROOT), "run", *overrides],
        capture_output=True, text=True, check=True, timeout=60, env=env,
    ).stdout  # fmt: skip
    (line,) = [ln for ln in out.splitlines() if "citf serve" in ln]
    return line


def test_run_serves_on_loopback_8000_by_default() -> None:
    assert _serve_line().endswith("--host 127.0.0.1 --port 8000")


def test_run_takes_host_and_port() -> None:
    assert _serve_line("HOST=0.0.0.0", "PORT=8123").endswith("--host 0.0.0.0 --port 8123")
