"""The canonical table: schema checks with one-line messages, and Parquet/CSV round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.table import (
    COLUMNS,
    read_track_table,
    recording_time_steps,
    validate_track_table,
    write_track_table,
)


def make_table(n: int = 5, vehicles: int = 2, dt: float = 0.1) -> pd.DataFrame:
    rows = []
    for v in range(vehicles):
        for k in range(n):
            rows.append(
                {"recording": "r1", "t": k * dt, "vehicle_id": v, "x": 10.0 * k * dt,
                 "y": 3.5 * v, "vx": 10.0, "vy": 0.0, "ax": 0.0, "ay": 0.0, "heading": 0.0,
                 "length": 4.5, "width": 1.8, "lane_id": v + 1 if k else None,
                 "vehicle_class": "car"}
            )  # fmt: skip
    df = pd.DataFrame(rows)
    df["lane_id"] = df["lane_id"].astype("Int64")
    return df


def test_valid_table_passes_and_reports_its_step() -> None:
    df = make_table()
    validate_track_table(df)
    assert recording_time_steps(df) == {"r1": pytest.approx(0.1)}


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.drop(columns=["heading"]), "missing column(s): heading"),
        (lambda d: d.assign(extra=1), "unexpected column(s): extra"),
        (lambda d: d.assign(x=["a"] * len(d)), "column 'x' is not numeric"),
        (lambda d: d.assign(vx=np.r_[np.nan, np.ones(len(d) - 1)]), "'vx' has NaN/inf at row 0"),
        (lambda d: d.assign(y=np.r_[np.inf, np.ones(len(d) - 1)]), "'y' has NaN/inf"),
        (lambda d: d.assign(length=0.0), "'length' is not positive"),
        (lambda d: pd.concat([d, d.iloc[[2]]]), "duplicate (recording, t, vehicle_id)"),
        (lambda d: d.drop(index=[2]).reset_index(drop=True), "non-uniform time step"),
        (lambda d: d.iloc[[0, 2, 1, 3, 4]].reset_index(drop=True), "time goes backwards"),
    ],
)
def test_each_problem_is_named_on_one_line(mutate: object, message: str) -> None:
    bad = mutate(make_table())  # type: ignore[operator]
    with pytest.raises(ValueError) as info:
        validate_track_table(bad)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_recordings_may_have_different_steps() -> None:
    a = make_table(dt=0.1)
    b = make_table(dt=0.04).assign(recording="r2")
    steps = recording_time_steps(pd.concat([a, b], ignore_index=True))
    assert steps == {"r1": pytest.approx(0.1), "r2": pytest.approx(0.04)}


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_round_trip_keeps_dtypes_and_missing_lanes(tmp_path: Path, suffix: str) -> None:
    df = make_table().sample(frac=1.0, random_state=0)  # writer sorts
    path = tmp_path / f"tracks{suffix}"
    write_track_table(df, path)
    back = read_track_table(path)
    assert list(back.columns) == list(COLUMNS)
    assert str(back["lane_id"].dtype) == "Int64"
    assert back["lane_id"].isna().sum() == 2
    assert back["vehicle_id"].dtype == np.int64
    assert back[["vehicle_id", "t"]].apply(tuple, axis=1).is_monotonic_increasing


def test_unknown_extension_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown table format"):
        write_track_table(make_table(), tmp_path / "tracks.txt")


def test_iter_recordings_reads_one_recording_at_a_time(tmp_path: Path) -> None:
    from citf_core.data.table import iter_recordings, read_track_table
    from tests.citf_core.sampling.test_pipeline import _table

    both = pd.concat(
        [_table("b", n=2, seconds=2.0), _table("a", n=3, seconds=2.0)], ignore_index=True
    )
    for suffix in (".parquet", ".csv"):
        path = tmp_path / f"t{suffix}"
        write_track_table(both, path)
        whole = read_track_table(path)
        parts = list(iter_recordings(path))
        assert [name for name, _ in parts] == ["a", "b"]
        for name, part in parts:
            expected = whole[whole["recording"] == name].reset_index(drop=True)
            pd.testing.assert_frame_equal(part.reset_index(drop=True), expected)
