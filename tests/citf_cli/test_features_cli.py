"""``citf features``: output contract and one-line errors with exit code 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_cli.main import main
from citf_core.features import OUTPUT_COLUMNS, compute_table_features
from tests.citf_core.features.scenes import as_arrays, random_tracks


def _table(seed: int = 0, dt_s: float = 0.1) -> pd.DataFrame:
    rows = random_tracks(seed, n_vehicles=6, n_frames=12, dt_s=dt_s)
    df = pd.DataFrame(rows, columns=["frame", "vehicle_id", "x", "y", "vx", "vy", "ax", "ay"])
    df.insert(0, "t", 100.0 + df.pop("frame") * dt_s)
    df["lane"] = "extra columns are ignored"
    return df


@pytest.mark.parametrize(
    "suffix_in,suffix_out", [(".csv", ".csv"), (".parquet", ".parquet"), (".csv", ".parquet")]
)
def test_writes_the_25_spec_columns_one_row_per_input_row(
    tmp_path: Path, suffix_in: str, suffix_out: str
) -> None:
    df = _table()
    src, out = tmp_path / f"in{suffix_in}", tmp_path / f"out{suffix_out}"
    df.to_csv(src, index=False) if suffix_in == ".csv" else df.to_parquet(src)
    assert main(["features", str(src), "--out", str(out)]) == 0
    got = pd.read_csv(out) if suffix_out == ".csv" else pd.read_parquet(out)
    assert tuple(got.columns) == OUTPUT_COLUMNS and len(got) == len(df)
    rows = random_tracks(0, n_vehicles=6, n_frames=12, dt_s=0.1)
    frame, ids, pos, vel, acc = as_arrays(rows)
    expected = compute_table_features(frame - frame.min(), ids, pos, vel, acc, 0.1)
    np.testing.assert_array_equal(got["frame"], frame - frame.min())
    np.testing.assert_array_equal(got["vehicle_id"], df["vehicle_id"])
    np.testing.assert_allclose(got.iloc[:, 2:].to_numpy(), expected, rtol=1e-12, atol=1e-12)


def _mutations() -> dict[str, tuple[object, str]]:
    def drop(df: pd.DataFrame) -> None:
        del df["vy"]

    def text(df: pd.DataFrame) -> None:
        df["x"] = df["x"].astype(object)
        df.loc[3, "x"] = "fast"

    def nan(df: pd.DataFrame) -> None:
        df.loc[4, "ax"] = np.nan

    def inf(df: pd.DataFrame) -> None:
        df.loc[2, "vx"] = np.inf

    def dup(df: pd.DataFrame) -> None:
        df.loc[1, ["t", "vehicle_id"]] = df.loc[0, ["t", "vehicle_id"]].to_numpy()

    def jitter(df: pd.DataFrame) -> None:
        df.loc[df["t"] == df["t"].max(), "t"] += 0.037

    def coincide(df: pd.DataFrame) -> None:
        first = df[df["t"] == df["t"].iloc[0]].index[:2]
        df.loc[first[1], ["x", "y"]] = df.loc[first[0], ["x", "y"]].to_numpy()

    return {
        "missing column": (drop, "missing column(s) vy"),
        "non-numeric": (text, "non-numeric value 'fast' in column 'x' at data row 4"),
        "nan": (nan, "NaN or infinite value nan in column 'ax' at data row 5"),
        "inf": (inf, "NaN or infinite value inf in column 'vx' at data row 3"),
        "duplicate": (dup, "appears twice in frame"),
        "non-uniform": (jitter, "non-uniform time step"),
        "coincident": (coincide, "coincident vehicles"),
    }


@pytest.mark.parametrize("case", list(_mutations()))
def test_bad_input_is_one_line_exit_2_and_no_output(
    tmp_path: Path, case: str, capsys: pytest.CaptureFixture[str]
) -> None:
    mutate, message = _mutations()[case]
    df = _table()
    mutate(df)  # type: ignore[operator]
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    df.to_csv(src, index=False)
    assert main(["features", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == [src]


@pytest.mark.parametrize("content", [b"\x00\x01\x02garbage", b""])
def test_unreadable_files(
    tmp_path: Path, content: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "in.parquet"
    src.write_bytes(content)
    assert main(["features", str(src), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot read parquet" in err


def test_missing_file_and_bad_extension(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["features", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["features", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o.json")]) == 2
    assert "unknown table format" in capsys.readouterr().err


def test_existing_output_survives_a_failed_run(tmp_path: Path) -> None:
    out = tmp_path / "out.csv"
    out.write_text("previous good result\n")
    df = _table()
    df.loc[0, "x"] = np.nan
    df.to_csv(tmp_path / "in.csv", index=False)
    assert main(["features", str(tmp_path / "in.csv"), "--out", str(out)]) == 2
    assert out.read_text() == "previous good result\n"


def test_help_of_every_command_explains_itself(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "features" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["features", "--help"])
    assert "25 columns" in capsys.readouterr().out
