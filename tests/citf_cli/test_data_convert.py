"""``citf data convert``: a tiny NGSIM file end to end, and one-line errors with exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_cli.main import main
from citf_core.data.table import read_track_table

NGSIM_HEADER = (
    "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,"
    "v_Length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,"
    "Time_Headway"
)


def ngsim_csv(path: Path, frames: range, frame_order: list[int] | None = None) -> Path:
    lines = [NGSIM_HEADER]
    for f in frame_order or list(frames):
        y = 50.0 + 4.0 * (f - frames[0])  # 40 ft/s
        lines.append(f"3,{f},{len(frames)},{f * 100},12.0,{y},0,0,16.0,6.0,2,40.0,0,2,0,0,0,0")
    path.write_text("\n".join(lines) + "\n")
    return path


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(args)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_convert_ngsim(tmp_path: Path, capsys: pytest.CaptureFixture[str], suffix: str) -> None:
    src = ngsim_csv(tmp_path / "trajectories.csv", range(100, 150))
    out = tmp_path / f"tracks{suffix}"
    code, err = run(["data", "convert", "--format", "ngsim", str(src), "--out", str(out),
                     "--no-progress"], capsys)  # fmt: skip
    assert code == 0, err
    df = read_track_table(out)
    assert len(df) == 50 and df["vehicle_id"].unique().tolist() == [300]
    np.testing.assert_allclose(df["vx"], 40.0 * 0.3048)
    assert "wrote 50 rows" in err


def test_convert_with_resampling(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = ngsim_csv(tmp_path / "trajectories.csv", range(100, 150))
    out = tmp_path / "tracks.parquet"
    code, err = run(["data", "convert", "--format", "ngsim", str(src), "--out", str(out),
                     "--hz", "5", "--no-progress"], capsys)  # fmt: skip
    assert code == 0, err
    assert np.allclose(np.diff(read_track_table(out)["t"]), 0.2)


def bad_inputs(tmp_path: Path) -> dict[str, tuple[list[str], str]]:
    good = ngsim_csv(tmp_path / "good.csv", range(10, 20))
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("a,b,c\n1,2,3\n")
    fcd = tmp_path / "back.csv"
    pd.DataFrame(
        {"timestep_time": [0.0, 0.2, 0.1], "vehicle_id": ["v", "v", "v"],
         "vehicle_x": 0.0, "vehicle_y": 0.0, "vehicle_angle": 90.0, "vehicle_speed": 1.0,
         "vehicle_type": "DEFAULT_VEHTYPE", "vehicle_lane": "e_0"}
    ).to_csv(fcd, index=False)  # fmt: skip
    twice = tmp_path / "twice.csv"
    pd.read_csv(fcd).assign(timestep_time=[0.0, 0.1, 0.1]).to_csv(twice, index=False)
    untyped = tmp_path / "untyped.csv"  # an empty vehicle_type cell: a TypeError inside
    pd.read_csv(fcd).assign(timestep_time=[0.0, 0.1, 0.2], vehicle_type=[None, None, None]).to_csv(
        untyped, index=False
    )
    out = str(tmp_path / "out.parquet")
    return {
        "unknown format": (["--format", "osm", str(good), "--out", out], "unknown format"),
        "missing input": (["--format", "ngsim", str(tmp_path / "nope.csv"), "--out", out],
                          "input not found"),
        "empty file": (["--format", "ngsim", str(empty), "--out", out], "error"),
        "wrong columns": (["--format", "ngsim", str(wrong), "--out", out], "missing column"),
        "time backwards": (["--format", "sumo", str(fcd), "--out", out], "time goes backwards"),
        "repeated time": (["--format", "sumo", str(twice), "--out", out], "duplicate"),
        "bad out suffix": (["--format", "ngsim", str(good), "--out", out + ".txt"],
                           "--out must end in"),
        "too short": (["--format", "ngsim", str(ngsim_csv(tmp_path / "s.csv", range(2))),
                       "--out", out], "no track with 3 or more samples"),
        "rate too high": (["--format", "ngsim", str(good), "--out", out, "--hz", "1e9"],
                          "--hz must be positive and at most"),  # 22 GB, then killed
        "infinite rate": (["--format", "ngsim", str(good), "--out", out, "--hz", "inf"],
                          "--hz must be positive and at most"),
        "untyped vehicle": (["--format", "sumo", str(untyped), "--out", out],
                            "untyped.csv: malformed input"),
    }  # fmt: skip


@pytest.mark.parametrize(
    "case", ["unknown format", "missing input", "empty file", "wrong columns",
             "time backwards", "repeated time", "bad out suffix", "too short",
             "rate too high", "infinite rate", "untyped vehicle"],
)  # fmt: skip
def test_bad_input_is_one_line_exit_2_and_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    args, message = bad_inputs(tmp_path)[case]
    code, err = run(["data", "convert", *args, "--no-progress"], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("citf data: error:") and message in err
    assert not list(tmp_path.glob("*.parquet")) and not list(tmp_path.glob(".*partial*"))


def test_sumo_command_rejects_bad_minutes(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, err = run(["data", "sumo", "--out", str(tmp_path / "s"), "--minutes", "-1",
                     "--seed", "1", "--no-progress"], capsys)  # fmt: skip
    assert code == 2 and "minutes must be positive" in err
    assert not (tmp_path / "s").exists()
