"""``citf cv``: writes cv.json and a summary; bad input is one line, exit 2, nothing
written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from citf_cli.main import main
from tests.citf_core.crossval.test_run import domains
from tests.citf_core.training.conftest import TINY_CITF

__all__ = ["domains"]


def _protocol_file(domains: dict[str, Path], tmp_path: Path, **changes: object) -> Path:
    protocol = {
        "domains": {
            "highway": {"samples": [str(domains["highway"])], "group_regex": r"hw-(\d+)_"},
            "urban": {"samples": [str(domains["urban"])], "group_regex": r"city-(\d+)"},
        },
        "folds": 3,
        "draws": 200,
        **changes,
    }
    path = tmp_path / "protocol.json"
    path.write_text(json.dumps(protocol))
    return path


def test_physics_recipe_writes_the_report(
    domains: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cv"
    code = main(
        [
            "cv",
            "--protocol",
            str(_protocol_file(domains, tmp_path)),
            "--recipe",
            "ca",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    report = json.loads((out / "cv.json").read_text())
    assert report["recipe"]["model"] == "ca" and report["complete"]
    assert "highway: 8 recordings" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("change", "recipe", "extra", "message"),
    [
        ({"folds": 9}, "cv", [], "cannot fill 9 folds"),
        ({"colour": 1}, "cv", [], "unknown keys ['colour']"),
        ({}, "lstm", [], "neither one of"),
        ({}, "cv", ["--run-folds", "a,b"], "--run-folds"),
        ({}, "cv", ["--run-folds", "5"], "folds to run"),
        ({}, "cv", ["--jobs", "0"], "--jobs"),
        ({}, "cv", ["--drop-frames", "4"], "--drop-frames must be one of (3, 5, 8)"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(
    domains: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    change: dict[str, object],
    recipe: str,
    extra: list[str],
    message: str,
) -> None:
    out = tmp_path / "cv"
    protocol = _protocol_file(domains, tmp_path, **change)
    code = main(["cv", "--protocol", str(protocol), "--recipe", recipe, "--out", str(out), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and "\n" not in err
    assert not out.exists()


def test_a_recipe_file_with_a_wrong_training_field_is_refused(
    domains: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recipe = tmp_path / "r.json"
    recipe.write_text(
        json.dumps({"model": "citf", "stages": [{"data": ["real"], "train": {"epochs": "4"}}]})
    )
    protocol = _protocol_file(domains, tmp_path)
    code = main(
        ["cv", "--protocol", str(protocol), "--recipe", str(recipe), "--out", str(tmp_path / "cv")]
    )
    assert code == 2 and "epochs must be int" in capsys.readouterr().err
    assert not (tmp_path / "cv").exists()


def test_compare_prints_and_writes_the_paired_ratios(
    domains: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    protocol = str(_protocol_file(domains, tmp_path))
    for kind in ("ca", "idm"):
        assert (
            main(["cv", "--protocol", protocol, "--recipe", kind, "--out", str(tmp_path / kind)])
            == 0
        )
    capsys.readouterr()
    out = tmp_path / "idm-over-ca.json"
    args = ["cv", "--protocol", protocol, "--compare", str(tmp_path / "idm"), str(tmp_path / "ca")]
    assert main([*args, "--out", str(out)]) == 0
    assert "RMSE 1-5 s" in capsys.readouterr().out
    assert set(json.loads(out.read_text())["domains"]) == {"highway", "urban"}
    assert main([*args, "--run-folds", "1"]) == 0
    assert "screening on folds [1] only" in capsys.readouterr().out


def test_selection_prints_and_writes_each_rules_ratios(
    domains: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    protocol = str(_protocol_file(domains, tmp_path))
    recipe = tmp_path / "tiny.json"
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    recipe.write_text(json.dumps({"model": "citf", "stages": [{"data": ["real"], "train": train}]}))
    run = tmp_path / "tiny"
    cv = ["cv", "--protocol", protocol]
    assert main([*cv, "--recipe", str(recipe), "--out", str(run), "--run-folds", "0"]) == 0
    capsys.readouterr()
    out = tmp_path / "selection.json"
    assert main([*cv, "--selection", str(run), "--run-folds", "0", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| most_probable |" in printed and "| nearest |" in printed
    assert json.loads(out.read_text())["folds"] == [0]
    assert main([*cv, "--selection", str(run)]) == 2  # folds 1 and 2 were not run
    assert "fold 1 has no result" in capsys.readouterr().err
    assert main([*cv, "--recipe", "ca", "--out", str(tmp_path / "ca")]) == 0
    assert main([*cv, "--selection", str(tmp_path / "ca")]) == 2
    assert "has no fold models" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--selection", "missing"], "no such run folder"),
        (["--selection", ".", "--recipe", "cv"], "give no --recipe"),
        (["--compare", "missing", "missing"], "no such run folder"),
        (["--compare", ".", ".", "--recipe", "cv"], "give no --recipe"),
        ([], "give --recipe and --out"),
    ],
)
def test_bad_compare_options_are_one_line_errors(
    domains: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    protocol = str(_protocol_file(domains, tmp_path))
    assert main(["cv", "--protocol", protocol, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
