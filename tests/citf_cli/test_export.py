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
