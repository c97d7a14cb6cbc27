"""``citf train`` and ``citf evaluate`` end to end through the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from citf_cli.main import main
from citf_core.model.checkpoint import load_checkpoint
from tests.citf_core.training.conftest import TINY_CITF


def _config(tmp_path: Path, **extra: object) -> Path:
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"batch_size": 16, "model_config": TINY_CITF, **extra}))
    return path


def test_train_then_fine_tune_then_evaluate(samples_dir: Path, tmp_path: Path) -> None:
    base, tuned = tmp_path / "base", tmp_path / "tuned"
    common = ["--data", str(samples_dir), "--threads", "1", "--epochs", "1"]
    assert main(["train", *common, "--out", str(base), "--config", str(_config(tmp_path))]) == 0
    args = ["train", *common, "--out", str(tuned), "--init", str(base / "last.pt")]
    assert main(args) == 0
    summary = json.loads((tuned / "summary.json").read_text())
    assert summary["init"] == str(base / "last.pt")
    # the tuned model kept the tiny architecture of its checkpoint, not the default sizes
    assert (
        load_checkpoint(tuned / "last.pt").model.config
        == load_checkpoint(base / "last.pt").model.config
    )
    out = tmp_path / "eval.json"
    assert (
        main(
            [
                "evaluate",
                "--model",
                str(tuned / "best.pt"),
                "--data",
                str(samples_dir),
                "--json",
                str(out),
            ]
        )
        == 0
    )
    result = json.loads(out.read_text())
    assert result["samples"] > 0 and set(result["rmse_m"]) == {"1", "2", "3", "4", "5"}


def test_the_scene_model_trains_exports_and_evaluates(
    samples_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run, exported, out = tmp_path / "run", tmp_path / "model", tmp_path / "eval.json"
    config = _config(tmp_path)
    args = ["train", "--data", str(samples_dir), "--threads", "1", "--epochs", "2"]
    assert main([*args, "--model", "citf-scene", "--config", str(config), "--out", str(run)]) == 0
    rows = (run / "metrics.csv").read_text().splitlines()[1:]
    assert len(rows) == 2 and all("nan" not in r for r in rows)
    err = capsys.readouterr().err.splitlines()
    epochs = [line for line in err if "train loss" in line]  # not the progress bar's lines
    assert [line.split(":")[0] for line in epochs] == ["epoch 1/2", "epoch 2/2"]
    assert all("val ADE" in line and "RMSE 5 s" in line for line in epochs)
    assert main(["export", str(run / "best.pt"), "--out", str(exported)]) == 0
    manifest = json.loads((exported / "manifest.json").read_text())
    assert manifest["model_kind"] == "citf-scene" and manifest["input_form"] == "scene"
    for model in (exported, run / "best.pt"):
        evaluate = ["evaluate", "--model", str(model), "--data", str(samples_dir)]
        assert main([*evaluate, "--json", str(out)]) == 0
        assert json.loads(out.read_text())["samples"] > 0


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--model", "transformer"], "model must be one of citf, citf-scene, lstm"),
        (["--resume"], "no"),
        (["--init", "missing.pt"], "checkpoint not found"),
    ],
)
def test_bad_training_options_are_one_line_errors(
    samples_dir: Path,
    tmp_path: Path,
    extra: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = [
        "train",
        "--data",
        str(samples_dir),
        "--out",
        str(tmp_path / "r"),
        "--epochs",
        "1",
        *extra,
    ]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_evaluate_rejects_bad_options(
    samples_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["evaluate", "--model", "cv", "--json", str(tmp_path / "o.json")]
    assert main([*base, "--data", str(samples_dir), "--drop-frames", "4"]) == 2
    assert main([*base, "--data", str(tmp_path / "nope")]) == 2
    assert main([*base, "--data", str(samples_dir), "--format", "xml"]) == 2
    assert main([*base, "--data", str(samples_dir), "--stride", "0"]) == 2  # ZeroDivisionError
    into_folder = ["evaluate", "--model", "cv", "--data", str(samples_dir), "--json"]
    assert main([*into_folder, str(tmp_path)]) == 2  # after the whole evaluation, before
    assert main([*into_folder, str(tmp_path / "no" / "o.json")]) == 2
    assert (
        main(
            [
                "evaluate",
                "--model",
                "no-such-model",
                "--data",
                str(samples_dir),
                "--json",
                str(tmp_path / "o.json"),
            ]
        )
        == 2
    )
    assert all("Traceback" not in line for line in capsys.readouterr().err.splitlines())


def test_a_run_folder_is_replaced_only_with_force(
    samples_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    args = ["train", "--data", str(samples_dir), "--threads", "1", "--epochs", "1"]
    args += ["--out", str(out), "--config", str(_config(tmp_path))]
    assert main(args) == 0
    rows = (out / "metrics.csv").read_text().splitlines()
    best = (out / "best.pt").read_bytes()
    capsys.readouterr()
    assert main([*args, "--seed", "3"]) == 2  # replaced best.pt and appended its rows
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "already holds a training run" in err, err
    assert (out / "best.pt").read_bytes() == best
    assert main([*args, "--seed", "3", "--force"]) == 0
    assert len((out / "metrics.csv").read_text().splitlines()) == len(rows)  # not appended
    assert json.loads((out / "summary.json").read_text())["train_config"]["seed"] == 3


def test_bad_configs_samples_and_states_are_one_line_errors(
    samples_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    listed = tmp_path / "listed"
    listed.mkdir()
    (listed / "manifest.json").write_text("[]")
    foreign = tmp_path / "foreign"  # samples cut with another sampler
    shutil.copytree(samples_dir, foreign)
    manifest = json.loads((foreign / "manifest.json").read_text())
    manifest["sampler"]["max_neighbors"] += 1
    (foreign / "manifest.json").write_text(json.dumps(manifest))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "state.pt").write_bytes(b"PK truncated")
    odd = tmp_path / "odd"  # _config writes DIR/config.json
    odd.mkdir()
    base = ["train", "--epochs", "1"]
    for args, message in [
        (["--data", str(samples_dir), "--out", str(tmp_path / "a"),
          "--config", str(_config(odd, threads=2.5))], "threads must be int"),
        (["--data", str(samples_dir), "--out", str(tmp_path / "b"),
          "--time-budget-min", "nan"], "time_budget_s must be float"),
        (["--data", str(listed), "--out", str(tmp_path / "c")], "not a samples manifest"),
        (["--data", str(samples_dir), str(foreign), "--out", str(tmp_path / "d")],
         "different sampler configurations (differ in ['max_neighbors'])"),
        (["--data", str(samples_dir), "--out", str(broken), "--resume",
          "--config", str(_config(tmp_path))], "not a resumable training state"),
    ]:  # fmt: skip
        capsys.readouterr()
        assert main([*base, *args]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
