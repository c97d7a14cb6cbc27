"""``citf_client`` stands alone: no server, no model library, no torch or FastAPI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Blocked modules fail to import, as where they are not installed (or not wanted).
BLOCKED = """
import sys
for name in ("service", "citf_core", "citf_cli", "torch", "fastapi", "numpy", "pandas"):
    sys.modules[name] = None
import citf_client
from citf_client import AsyncCitfClient, CitfClient, Vehicle
print(sorted(citf_client.__all__)[0])
"""


def test_the_client_imports_without_the_server_or_the_model_library() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", BLOCKED], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "Answer"
