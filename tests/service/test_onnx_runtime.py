"""The service on ONNX Runtime: chosen by default where the export has model.onnx, and
answering what the TorchScript form answers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import ServiceSettings
from tests.service.conftest import stream_bodies


def _paths(client: TestClient, bodies: list[dict]) -> np.ndarray:
    """(objects, modes, points + 1, 2): each mode's path and its confidence, in the order
    of the mode's maneuvers (the answer orders paths by confidence, near ties included)."""
    last = [client.post("/v1/predict", json=b).json() for b in bodies][-1]
    rows = []
    for obj in last["objects"]:
        paths = sorted(obj["predicted_paths"], key=lambda p: (p["lateral"], p["longitudinal"]))
        rows.append([[[q["x"], q["y"]] for q in p["path"]] + [[p["confidence"], 0]] for p in paths])
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("parts", [1, 2])
def test_the_default_runtime_is_onnx_and_answers_as_torchscript(
    scene_model_dir: Path, parts: int
) -> None:
    bodies = [{**b, "kinematic_fallback": False} for b in stream_bodies("s")]
    answers = {}
    for runtime in ("auto", "torchscript"):
        settings = ServiceSettings(
            model_path=scene_model_dir, warmup=False, runtime=runtime, inference_parts=parts
        )
        with TestClient(create_app(settings)) as client:
            assert client.get("/v1/model").json()["runtime"] == (
                "onnx" if runtime == "auto" else "torchscript"
            )
            answers[runtime] = _paths(client, bodies)
    assert answers["auto"].shape == answers["torchscript"].shape
    assert answers["auto"].size > 0
    np.testing.assert_allclose(answers["auto"], answers["torchscript"], atol=0.02)
