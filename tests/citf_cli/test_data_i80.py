"""``citf data convert --format i80-carfollowing`` and ``citf data samples --mirror``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from citf_cli.main import main
from citf_core.data.table import read_track_table
from citf_core.sampling.shards import load_split
from tests.citf_core.data.sources.test_i80_carfollowing import pair_rows, write_pairs


def _pairs(tmp_path: Path) -> Path:
    return write_pairs(
        tmp_path / "pairs.parquet",
        [pair_rows(47, 39, np.arange(500, 800)), pair_rows(60, 55, np.arange(900, 1200))],
    )


def _convert(src: Path, out: Path) -> int:
    args = ["data", "convert", "--format", "i80-carfollowing", str(src), "--out", str(out)]
    return main([*args, "--no-progress"])


def test_convert_and_sample_with_mirror(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    table = tmp_path / "i80.parquet"
    assert _convert(_pairs(tmp_path), table) == 0
    assert "wrote 1200 rows" in capsys.readouterr().err
    assert sorted(read_track_table(table)["recording"].unique()) == [
        "I80CF-47-39_p39", "I80CF-60-55_p55",
    ]  # fmt: skip
    out = tmp_path / "samples"
    args = ["data", "samples", str(table), "--out", str(out), "--split-by", "recording",
            "--group-regex", r"_p(\d+)", "--test-groups", "55", "--mirror",
            "--no-progress"]  # fmt: skip
    assert main(args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["derived"]["mirror"]["enabled"] is True
    assert manifest["derived"]["mirror"]["recordings"] == ["I80CF-47-39_p39~mirror"]  # train only
    train, test = load_split(out, "train"), load_split(out, "test")
    assert manifest["derived"]["mirror"]["train_samples"] == len(train) // 2 == len(test)
    assert set(test.recording) == {"I80CF-60-55_p55"}
    assert "of train mirror copies" in capsys.readouterr().out


@pytest.mark.parametrize("case", ["missing column", "no rows", "empty file"])
def test_bad_input_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    bad = tmp_path / "bad.parquet"
    rows = pair_rows(47, 39, np.arange(500, 600))
    if case == "missing column":
        rows.drop(columns=["preceding_length"]).to_parquet(bad)
    elif case == "no rows":
        rows.iloc[:0].to_parquet(bad)
    else:
        bad.write_bytes(b"")
    assert _convert(bad, tmp_path / "out.parquet") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("citf data: error:"), err
    expected = {"missing column": "preceding_length", "no rows": "no data rows"}
    assert expected.get(case, "not a readable pairs table") in err
    assert not list(tmp_path.glob("out*")) and not list(tmp_path.glob(".*partial*"))
