"""``citf serve``: one-line errors (exit 2) for a missing or corrupt model and bad settings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from citf_cli.main import main
from citf_core.model import build_model, export_model


def test_missing_model_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    assert main(["serve", "--model", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not found" in err


def test_corrupt_model_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    (tmp_path / "manifest.json").write_text("{not json")
    assert main(["serve", "--model", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "corrupt manifest" in err


def test_off_grid_sampler_config_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    out = export_model(build_model("cv"), tmp_path / "m")
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["sampler_config"]["bogus"] = 1  # failed at app start-up with a traceback before
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert main(["serve", "--model", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "sampler configuration is not valid" in err


def test_invalid_setting_is_a_one_line_error(
    tmp_path: Path,
    capsys,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("CITF_MAX_BATCH", "0")
    assert main(["serve", "--model", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "CITF_MAX_BATCH" in err


def test_a_port_in_use_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    import socket

    out = export_model(build_model("cv"), tmp_path / "m")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        # uvicorn exited 3 with its own log lines and no citf error
        assert main(["serve", "--model", str(out), "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"cannot listen on 127.0.0.1:{port}" in err, err
    assert main(["serve", "--model", str(out), "--host", "no such host"]) == 2
    assert "cannot listen on no such host" in capsys.readouterr().err


def test_a_runtime_the_export_lacks_is_a_one_line_error(
    tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = export_model(build_model("citf-scene"), tmp_path / "m")
    monkeypatch.setenv("CITF_RUNTIME", "onnx")
    assert main(["serve", "--model", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no model.onnx (export with --onnx)" in err
    monkeypatch.setenv("CITF_RUNTIME", "tflite")
    assert main(["serve", "--model", str(out)]) == 2
    assert "CITF_RUNTIME" in capsys.readouterr().err
