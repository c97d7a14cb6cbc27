"""``citf data samples`` end to end, on a real US-101 scene when it is there."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from citf_cli.main import main
from tests.citf_core.sampling.test_pipeline import _table

US101 = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "ngsim-us101-commonroad"


def _write(tmp_path: Path, name: str = "tracks.parquet") -> Path:
    path = tmp_path / name
    _table("rec-1").to_parquet(path)
    return path


def test_writes_shards_and_manifest(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "samples"
    assert (
        main(
            [
                "data",
                "samples",
                str(_write(tmp_path)),
                "--out",
                str(out),
                "--stride",
                "2",
                "--no-progress",
            ]
        )
        == 0
    )
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["sampler"]["history_steps"] == 16 and manifest["feature_schema_version"] == 1
    assert manifest["sampler"]["neighbor_ahead_scale"] == 1.0
    assert sum(manifest["counts"].values()) > 0
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--drop-frames", "4"], "--drop-frames must be one of"),
        (["--split-by", "scene"], "split must be 'track', 'recording' or 'none'"),
        (["--stride", "0"], "--stride must be at least 1"),
        (["--fraction", "1.5"], "fraction must be in"),
        (["--thin", "1.0"], "--thin must be in (0, 1)"),
        (["--thin", "0"], "--thin must be in (0, 1)"),
        (["--short-history", "nan"], "--short-history must be a positive number of seconds"),
        (["--short-history", "3"], "the short history must be between 0.2 s and 2.8 s, got 3 s"),
        (["--neighbor-ahead-scale", "0"], "neighbor_ahead_scale must be a positive finite"),
        (["--neighbor-ahead-scale", "inf"], "neighbor_ahead_scale must be a positive finite"),
        (["--neighbor-lateral-scale", "-1"], "neighbor_lateral_scale must be a positive finite"),
        (["--split-by", "recording", "--group-regex", "("], "not a regular expression"),
        # a typo: its scenes went to train, and val stayed empty without a word
        (
            ["--split-by", "recording", "--group-regex", r"rec-(\d+)", "--val-groups", "7"],
            "name groups no recording is in: ['7'] (the inputs' groups: ['1'])",
        ),
    ],
)
def test_bad_options_are_one_line_errors(
    tmp_path: Path, extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["data", "samples", str(_write(tmp_path)), "--out", str(tmp_path / "o"), *extra]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not (tmp_path / "o").exists()


def test_bad_inputs_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.parquet"
    _table("r").drop(columns=["vx"]).to_parquet(bad)
    empty = tmp_path / "empty.parquet"
    _table("r").iloc[:0].to_parquet(empty)
    for path, message in [
        (bad, "vx"),
        (empty, "no rows"),
        (tmp_path / "missing.parquet", "no such file"),
    ]:
        assert main(["data", "samples", str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
    backwards = tmp_path / "backwards.csv"
    df = _table("r")
    df.loc[5, "t"] = -1.0
    df.to_csv(backwards, index=False)
    assert main(["data", "samples", str(backwards), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "time goes backwards" in err and "Traceback" not in err


@pytest.mark.skipif(not US101.is_dir(), reason="real US-101 scenes not found at ../shared/data")
def test_real_us101_scenes_split_by_scene_number(tmp_path: Path) -> None:
    table = tmp_path / "us101.parquet"
    files = sorted(US101.glob("USA_US101-1*_1_T-1.xml"))[:3]
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for f in files:
        (scenes / f.name).symlink_to(f.resolve())
    assert (
        main(
            [
                "data",
                "convert",
                "--format",
                "commonroad",
                str(scenes),
                "--out",
                str(table),
                "--no-progress",
            ]
        )
        == 0
    )
    out = tmp_path / "samples"
    groups = [f.name.split("-")[1].split("_")[0] for f in files]
    args = [
        "data",
        "samples",
        str(table),
        "--out",
        str(out),
        "--split-by",
        "recording",
        "--group-regex",
        r"US101-(\d+)_",
        "--test-groups",
        groups[-1],
        "--no-progress",
    ]
    assert main(args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"]["test"] > 0 and manifest["counts"]["train"] > 0
    from citf_core.sampling.shards import load_split

    test = load_split(out, "test")
    assert set(test.recording) == {files[-1].stem}
    kin = test.tensors["kinematics"].numpy()
    assert np.isfinite(kin).all() and np.abs(kin[:, 0, -1, :2]).max() < 1e-4  # target at origin


def test_out_is_replaced_only_when_it_is_a_samples_directory_without_the_inputs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = _write(tmp_path)
    good = tmp_path / "good"
    assert main(["data", "samples", str(table), "--out", str(good)]) == 0
    kept = sorted(p.name for p in good.iterdir())
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    inside = tmp_path / "holds-input"
    inside.mkdir()
    moved = inside / table.name
    moved.write_bytes(table.read_bytes())
    (inside / "manifest.json").write_text("{}")
    one_row = tmp_path / "one.csv"
    _table("r").iloc[:1].to_csv(one_row, index=False)
    for args, message in [
        ([str(table), "--out", str(other)], "not a samples directory"),
        ([str(moved), "--out", str(inside)], "lies inside --out"),
        ([str(table), "--out", str(table)], "is a file"),
        ([str(one_row), "--out", str(good)], "no samples"),  # wrote 0 over good samples
        ([str(table), "--out", str(good), "--stride", "100000"], "no samples"),
    ]:
        capsys.readouterr()
        assert main(["data", "samples", *args]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
    assert (other / "notes.txt").read_text() == "mine" and moved.is_file()
    assert sorted(p.name for p in good.iterdir()) == kept
