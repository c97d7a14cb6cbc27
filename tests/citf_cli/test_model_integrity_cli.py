"""``citf serve`` refuses a model its manifest does not describe with one line and exit
2; ``citf export --refresh-manifest`` rewrites a manifest and leaves the model file alone."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from citf_cli.main import main
from citf_core.model import build_model, export_model, load_exported


@pytest.fixture(autouse=True)
def one_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)  # shared 2-core machine: see tests/citf_core/model/conftest.py
    yield
    torch.set_num_threads(previous)


def _scene(tmp_path: Path) -> Path:
    torch.manual_seed(0)
    return export_model(build_model("citf-scene").eval(), tmp_path / "scene")


def _edit(out: Path, **changes: object) -> None:
    manifest = json.loads((out / "manifest.json").read_text())
    for key, value in changes.items():
        if key == "history_steps":
            manifest["sampler_config"][key] = value
        manifest[key] = value
    (out / "manifest.json").write_text(json.dumps(manifest))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"history_steps": 20}, "history_steps = 20 is not its model_config's 16"),
        ({"n_modes": 6, "mode_names": list("abcdef")}, "output_signature"),
    ],
)
def test_serve_refuses_an_edited_manifest_in_one_line(
    tmp_path: Path, capsys, changes: dict[str, object], message: str
) -> None:
    out = _scene(tmp_path)
    _edit(out, **changes)  # history 20 exited 3 with tracebacks; 6 modes served 500s
    assert main(["serve", "--model", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err


def test_serve_refuses_another_models_file_in_one_line(tmp_path: Path, capsys) -> None:
    out = _scene(tmp_path)
    lstm = export_model(build_model("lstm").eval(), tmp_path / "lstm")
    shutil.copyfile(lstm / "model.ts", out / "model.ts")
    assert main(["serve", "--model", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "is not the model its manifest describes" in err


def test_refresh_manifest_keeps_the_model_file(tmp_path: Path, capsys) -> None:
    out = _scene(tmp_path)
    written = json.loads((out / "manifest.json").read_text())
    old = {k: v for k, v in written.items() if k not in ("model_sha256", "output_signature")}
    (out / "manifest.json").write_text(json.dumps(old))
    model_bytes = (out / "model.ts").read_bytes()
    assert main(["export", "--refresh-manifest", "--out", str(out)]) == 0
    assert "refreshed" in capsys.readouterr().out
    assert (out / "model.ts").read_bytes() == model_bytes
    assert load_exported(out).manifest == written


def test_refresh_manifest_refuses_other_arguments_in_one_line(tmp_path: Path, capsys) -> None:
    out = _scene(tmp_path)
    assert main(["export", "--refresh-manifest", "--untrained", "--out", str(out)]) == 2
    assert main(["export", "--refresh-manifest", "--out", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "takes only --out" in err[0] and "no model.ts" in err[1]
