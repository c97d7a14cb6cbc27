"""Fixtures: one untrained exported model per test run, apps built by create_app."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import torch
from fastapi.testclient import TestClient

from citf_cli.main import main
from citf_core.model import ExportedModel, load_exported
from service.app import create_app
from service.settings import ServiceSettings


@pytest.fixture(scope="session")
def model_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models") / "citf-untrained"
    assert main(["export", "--untrained", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def scene_model_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models") / "citf-scene-untrained"
    argv = ["export", "--untrained", "--kind", "citf-scene", "--onnx", "--out", str(out)]
    assert main(argv) == 0
    return out


@pytest.fixture(scope="session")
def scene_model(scene_model_dir: Path) -> ExportedModel:
    """The TorchScript form (the export also has model.onnx: see test_onnx_runtime)."""
    torch.set_num_threads(1)
    return load_exported(scene_model_dir)


@pytest.fixture
def scene_client(scene_model_dir: Path, scene_model: ExportedModel) -> Iterator[TestClient]:
    with make_client(scene_model_dir, scene_model) as c:
        yield c


@pytest.fixture(scope="session")
def model(model_dir: Path) -> ExportedModel:
    torch.set_num_threads(1)  # shared 2-core machine
    return load_exported(model_dir)


def make_client(model_dir: Path, model: ExportedModel, **overrides: Any) -> TestClient:
    settings = ServiceSettings(model_path=model_dir, warmup=False, **overrides)
    return TestClient(create_app(settings, model))


@pytest.fixture
def client(model_dir: Path, model: ExportedModel) -> Iterator[TestClient]:
    with make_client(model_dir, model) as c:
        yield c


def vehicles(t: float, n: int = 5, **extra: Any) -> list[dict[str, Any]]:
    """n vehicles in three lanes at 20-24 m/s at time t (JSON dicts)."""
    return [
        {"id": i, "x": 10.0 * i + (20.0 + i) * t, "y": 3.5 * (i % 3), "vx": 20.0 + i, "vy": 0.0,
         **extra}
        for i in range(n)
    ]  # fmt: skip


def stream_bodies(session_id: str | None, seconds: float = 3.4, n: int = 5) -> list[dict[str, Any]]:
    """10 Hz snapshots from t = 0; full history (3 s on the 5 Hz grid) from t = 3.0."""
    return [
        {"session_id": session_id, "timestamp": f / 10, "vehicles": vehicles(f / 10, n)}
        for f in range(round(seconds * 10) + 1)
    ]
