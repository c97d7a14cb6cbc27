"""``citf export``: untrained and checkpoint exports, and one-line user errors (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from citf_cli.main import main
from citf_core.model import CITF, CITFConfig, load_exported, save_checkpoint


@pytest.fixture(autouse=True)
def one_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)  # shared 2-core machine: see tests/citf_core/model/conftest.py
    yield
    torch.set_num_threads(previous)


def test_untrained_export_loads(tmp_path: Path, capsys) -> None:
    assert main(["export", "--untrained", "--out", str(tmp_path / "m")]) == 0
    assert "parameters" in capsys.readouterr().out
    loaded = load_exported(tmp_path / "m")
    assert loaded.manifest["model_kind"] == "citf"
    assert loaded.manifest["training_summary"]["untrained"] is True
    assert loaded.manifest["n_modes"] == 9


def test_untrained_physics_and_ablation(tmp_path: Path) -> None:
    assert main(["export", "--untrained", "--kind", "cv", "--out", str(tmp_path / "cv")]) == 0
    assert load_exported(tmp_path / "cv").manifest["n_modes"] == 1
    assert main(["export", "--untrained", "--ablation", "E", "--out", str(tmp_path / "e")]) == 0
    assert load_exported(tmp_path / "e").manifest["model_config"]["multimodal"] is False


def test_checkpoint_export_carries_summary_and_metrics(tmp_path: Path) -> None:
    ckpt = save_checkpoint(tmp_path / "c.pt", CITF(CITFConfig()), {"samples": 5}, {"ade_m": 2.5})
    assert main(["export", str(ckpt), "--out", str(tmp_path / "m")]) == 0
    manifest = json.loads((tmp_path / "m" / "manifest.json").read_text())
    assert manifest["training_summary"] == {"samples": 5}
    assert manifest["metrics"] == {"ade_m": 2.5}


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["export", "--out", "X"], "exactly one"),
        (["export", "CK", "--untrained", "--out", "X"], "exactly one"),
        (["export", "missing.pt", "--out", "X"], "checkpoint not found"),
        (["export", "--untrained", "--kind", "gpt", "--out", "X"], "unknown --kind"),
        (["export", "--untrained", "--ablation", "Z", "--out", "X"], "unknown ablation"),
        (["export", "--untrained", "--seed", str(10**20), "--out", "X"], "--seed"),
        (["export", "--untrained", "--onnx", "--out", "X"], "scene-centric model"),
    ],
)
def test_user_errors_are_one_line(argv: list[str], message: str, tmp_path: Path, capsys) -> None:
    argv = [str(tmp_path / a) if a in ("X", "CK", "missing.pt") else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_existing_export_needs_force(tmp_path: Path, capsys) -> None:
    out = str(tmp_path / "m")
    assert main(["export", "--untrained", "--kind", "ca", "--out", out]) == 0
    assert main(["export", "--untrained", "--kind", "ca", "--out", out]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["export", "--untrained", "--kind", "ca", "--out", out, "--force"]) == 0


def _cv_report(path: Path, complete: bool = True) -> Path:
    entry = {"value": 1.0, "ci": [0.9, 1.1]}
    domain = {
        "metrics": {"ade_m": entry},
        "ratio_to_cv": {"ade_m": entry},
        "points_at_horizon": {"1": 10},
        "windows": 12,
        "per_fold": [],
    }
    recipe = {"name": "r", "model": "citf-scene", "derived": ["mirror", "smooth"], "stages": []}
    report = {
        "recipe": recipe,
        "protocol": {"folds": 5},
        "complete": complete,
        "domains": {"urban": domain},
    }
    path.write_text(json.dumps(report))
    return path


def test_a_cross_validated_report_replaces_the_checkpoints_metrics(tmp_path: Path) -> None:
    ckpt = save_checkpoint(tmp_path / "c.pt", CITF(CITFConfig()), metrics={"ade_m": 0.1})
    out = tmp_path / "m"
    report = _cv_report(tmp_path / "cv.json")
    assert main(["export", str(ckpt), "--out", str(out), "--cv-report", str(report)]) == 0
    metrics = load_exported(out).manifest["metrics"]["cross_validated"]
    assert metrics["recipe"] == "r" and metrics["domains"]["urban"]["windows"] == 12
    assert metrics["recipe_spec"]["derived"] == ["mirror", "smooth"] and metrics["folds"] == 5
    assert "per_fold" not in metrics["domains"]["urban"]


@pytest.mark.parametrize(
    ("content", "message"), [("{}", "not a citf cv report"), (None, "only some folds")]
)
def test_a_bad_cv_report_is_one_line(tmp_path: Path, capsys, content, message) -> None:
    ckpt = save_checkpoint(tmp_path / "c.pt", CITF(CITFConfig()))
    report = tmp_path / "cv.json"
    if content is None:
        _cv_report(report, complete=False)
    else:
        report.write_text(content)
    args = ["export", str(ckpt), "--out", str(tmp_path / "m"), "--cv-report", str(report)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m" / "manifest.json").exists()
