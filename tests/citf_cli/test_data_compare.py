"""``citf data compare``: a Markdown table, JSON and a PNG; bad input is exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from citf_cli.main import main
from citf_core.data.table import write_track_table
from tests.citf_core.data.calibration.test_measures import lane_change_track, straight


def test_compare_writes_table_json_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    write_track_table(
        pd.concat([straight(0, 20.0, 0.0), straight(1, 20.0, 40.0)]), tmp_path / "a.parquet"
    )
    write_track_table(lane_change_track(3.0), tmp_path / "b1.parquet")
    write_track_table(lane_change_track(2.0), tmp_path / "b2.parquet")
    code = main(
        [
            "data",
            "compare",
            f"a={tmp_path / 'a.parquet'}",
            f"b={tmp_path / 'b*.parquet'}",
            "--json",
            str(tmp_path / "c.json"),
            "--plots",
            str(tmp_path / "c.png"),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert out.startswith("| measure | a | b |") and "lane changes per vehicle-km" in out
    summary = json.loads((tmp_path / "c.json").read_text())
    assert summary["b"]["lane_changes"] == 2 and summary["a"]["lane_changes"] == 0
    assert len(summary["b"]["tables"]) == 2
    assert (tmp_path / "c.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "args, message",
    [
        (["nogroup"], "expected NAME=GLOB"),
        (["a=/no/such/*.parquet"], "no table matches"),
        (["a=x", "--plots", "p.pdf"], "--plots must end in .png"),
    ],
)
def test_bad_input_is_one_line_exit_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["data", "compare", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err


def test_spacetime_plots_a_road_and_refuses_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    table = tmp_path / "road.parquet"
    write_track_table(pd.concat([straight(0, 20.0, 0.0), straight(1, 10.0, 40.0)]), table)
    assert main(["data", "spacetime", str(table), "--out", str(tmp_path / "st.png")]) == 0
    assert (tmp_path / "st.png").stat().st_size > 1000
    assert main(["data", "spacetime", str(table), "--out", str(tmp_path / "st.jpg")]) == 2
    assert (
        main(["data", "spacetime", str(table), "--out", str(tmp_path / "x.png"), "--lane", "9"])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "must end in .png" in err[0] and "no rows" in err[1]
    assert not (tmp_path / "x.png").exists()
