"""``citf features``: one computation per recording, and the time step of a table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_cli.commands.features import grid_frames, infer_dt
from citf_cli.main import main
from citf_core.features import OUTPUT_COLUMNS
from tests.citf_core.features.scenes import random_tracks

COLUMNS = ["frame", "vehicle_id", "x", "y", "vx", "vy", "ax", "ay"]


def _table(seed: int, dt_s: float = 0.1) -> pd.DataFrame:
    df = pd.DataFrame(random_tracks(seed, n_vehicles=6, n_frames=12, dt_s=dt_s), columns=COLUMNS)
    df.insert(0, "t", df.pop("frame") * dt_s)
    return df


def _features(tmp_path: Path, df: pd.DataFrame, *extra: str) -> tuple[int, pd.DataFrame | None]:
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    df.to_csv(src, index=False)
    code = main(["features", str(src), "--out", str(out), *extra])
    return code, pd.read_csv(out) if code == 0 else None


def test_each_recording_on_its_own(tmp_path: Path) -> None:
    # As `citf data convert` writes them: the same ids and times in every recording.
    a, b = _table(0), _table(1, dt_s=0.2)
    both = pd.concat([a.assign(recording="us101-a"), b.assign(recording="us101-b")])
    both = both.sample(frac=1.0, random_state=0).reset_index(drop=True)  # rows interleaved
    code, got = _features(tmp_path, both)
    assert code == 0 and got is not None
    assert tuple(got.columns) == ("recording", *OUTPUT_COLUMNS) and len(got) == len(both)
    assert got["recording"].tolist() == both["recording"].tolist()
    for name, alone in (("us101-a", a), ("us101-b", b)):
        code, expected = _features(tmp_path, alone)
        assert code == 0 and expected is not None
        rows = got[got["recording"] == name].drop(columns="recording")
        mine = both[both["recording"] == name]
        order = np.lexsort((mine["vehicle_id"], mine["t"]))
        want = expected.iloc[np.lexsort((alone["vehicle_id"], alone["t"]))]
        # Row order changes only the summation order within a frame.
        np.testing.assert_allclose(
            rows.iloc[order].to_numpy(float), want.to_numpy(float), atol=1e-9
        )


def test_a_missing_recording_name_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    df = _table(0).assign(recording="r")
    df.loc[3, "recording"] = None
    assert _features(tmp_path, df)[0] == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "missing recording at data row 4" in err, err


def test_one_stray_time_is_refused_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    df = _table(0)
    stray = df[df["vehicle_id"] == df["vehicle_id"].iloc[0]].iloc[[0]].assign(t=0.45)
    df = pd.concat([df, stray], ignore_index=True)  # a 10 Hz table that is not 20 Hz
    assert _features(tmp_path, df)[0] == 2
    err = capsys.readouterr().err.strip()
    vid = int(stray["vehicle_id"].iloc[0])
    assert err.count("\n") == 0 and "non-uniform time step" in err, err
    assert f"data row {len(df)} (t=0.45, vehicle_id={vid})" in err and "0.1 s grid" in err


def test_dt_s_sets_the_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = _table(0, dt_s=0.2)  # every vehicle every other 10 Hz frame: the commonest gap is 0.2
    code, inferred = _features(tmp_path, df)
    assert code == 0 and inferred is not None
    np.testing.assert_array_equal(inferred["frame"], np.rint((df["t"] - df["t"].min()) / 0.2))
    code, given = _features(tmp_path, df, "--dt-s", "0.1")
    assert code == 0 and given is not None
    np.testing.assert_array_equal(given["frame"], np.rint((df["t"] - df["t"].min()) / 0.1))
    for bad, message in [("0.03", "given by --dt-s"), ("0", "--dt-s must be"),
                         ("nan", "--dt-s must be"), ("-0.1", "--dt-s must be")]:  # fmt: skip
        assert _features(tmp_path, df, f"--dt-s={bad}")[0] == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and message in err, (bad, err)


@pytest.mark.parametrize(
    "t_s,vehicle,dt_s",
    [
        ([0.0, 0.1, 0.2, 0.3, 0.0, 0.2, 0.4], [1, 1, 1, 1, 2, 2, 2], 0.1),  # the mode, not min
        ([0.0, 0.05, 0.1, 0.2, 0.3, 0.4], [1, 1, 1, 1, 1, 1], 0.1),
        ([100.1, 100.2, 100.3, 100.1, 100.2], [7, 7, 7, 8, 8], 0.1),  # float noise rounds off
        ([0.0, 0.2, 0.4, 0.6], [1, 2, 3, 4], 0.2),  # no vehicle seen twice: distinct times
        ([3.0, 3.0], [1, 2], None),  # one time: nothing to infer from
    ],
)
def test_infer_dt(t_s: list[float], vehicle: list[int], dt_s: float | None) -> None:
    assert infer_dt(np.array(t_s), np.array(vehicle)) == dt_s


def test_grid_frames_follow_the_grid_most_times_lie_on() -> None:
    frame, off = grid_frames(np.array([0.45, 0.5, 0.6, 0.7, 0.8]), 0.1)
    assert off == 0  # the earliest time is the stray one
    frame, off = grid_frames(np.array([1.0, 1.2, 1.1 + 1e-9, 1.3]), 0.1)
    assert off is None and frame.tolist() == [0, 2, 1, 3]
