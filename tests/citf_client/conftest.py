"""One real ``citf serve`` (untrained model) for the client tests, and straight-road scenes."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.service.conftest import model_dir
from tests.service.serve import running_server

__all__ = ["model_dir"]


@pytest.fixture(scope="package")
def server_url(model_dir: Path) -> Iterator[str]:
    with running_server(model_dir) as port:
        yield f"http://127.0.0.1:{port}"


def road(t_s: float, n: int = 2) -> list[dict[str, Any]]:
    """``n`` vehicles at 20 m/s along x, one per lane 3.7 m apart, at time ``t_s``."""
    return [
        {"id": i + 1, "x": 20.0 * t_s + 12.0 * i, "y": 3.7 * i, "vx": 20.0, "vy": 0.0,
         "heading": 0.0, "length": 4.5, "width": 1.8}
        for i in range(n)
    ]  # fmt: skip


def snapshots(seconds: float, rate_hz: float = 5.0) -> list[tuple[float, list[dict[str, Any]]]]:
    """``(t, vehicles)`` from 0 to ``seconds`` at ``rate_hz``."""
    steps = round(seconds * rate_hz)
    return [(round(k / rate_hz, 6), road(k / rate_hz)) for k in range(steps + 1)]
