"""The service's model version hashes the model file and its manifest together: an edit
of the manifest that changes the predictions (``max_neighbors`` 8 -> 4) changes it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from citf_core.model import ExportedModel, load_exported
from tests.service.conftest import make_client


def _version(model_dir: Path, model: ExportedModel) -> str:
    with make_client(model_dir, model) as client:
        served = client.get("/v1/model").json()["version"]
        answer = client.post("/v1/predict", json={"timestamp": 1.0, "vehicles": []}).json()
    assert answer["model"]["version"] == served == model.version
    return served


def test_editing_the_manifest_changes_the_version(
    tmp_path: Path, scene_model_dir: Path, scene_model: ExportedModel
) -> None:
    before = _version(scene_model_dir, scene_model)
    edited = tmp_path / scene_model_dir.name
    shutil.copytree(scene_model_dir, edited)
    manifest = json.loads((edited / "manifest.json").read_text())
    manifest["sampler_config"]["max_neighbors"] = 4  # was the same version (model.ts only)
    (edited / "manifest.json").write_text(json.dumps(manifest))
    after = _version(edited, load_exported(edited))
    assert after != before
