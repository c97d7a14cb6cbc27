"""NGSIM I-80 car-following pairs: units, axes, one recording per pair, gaps, the leader."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.car_following import follower_track_ids, platoons
from citf_core.data.sources import make_source
from citf_core.data.sources.i80_carfollowing import I80CarFollowingSource
from citf_core.data.table import recording_time_steps, validate_track_table

CATEGORIES = ("vehicle_id", "v_class", "lane_id", "preceding", "preceding_class")


def pair_rows(
    follower: int,
    leader: int,
    frames: np.ndarray,
    lane: int = 2,
    gap_m: float = 20.0,
    leader_class: int = 2,
) -> pd.DataFrame:
    """Rows of one pair as the published file has them: the follower's, leader as preceding_*."""
    t = np.arange(frames.size) * 0.1  # the file's own clock, which ignores frame gaps
    y = 20.0 + 10.0 * (frames - frames[0]) * 0.1  # front bumper, 10 m/s
    return pd.DataFrame(
        {"pair_id": f"{follower}-{leader}", "time": t, "duration": t[-1],
         "vehicle_id": str(follower), "frame_id": frames.astype(float),
         "local_x": 5.2 + 0.1 * np.sin(t), "local_y": y, "v_length": 4.5, "v_width": 1.8,
         "v_class": "2", "v_vel": 10.0, "v_acc": 0.0, "lane_id": str(lane),
         "preceding": str(leader), "space_headway": gap_m, "time_headway": gap_m / 10.0,
         "preceding_local_y": y + gap_m, "preceding_length": 4.8, "preceding_width": 2.0,
         "preceding_class": str(leader_class), "preceding_vel": 10.0, "preceding_acc": 0.0}
    )  # fmt: skip


def write_pairs(path: Path, parts: list[pd.DataFrame]) -> Path:
    """The pairs as a parquet file with the published file's categorical columns."""
    df = pd.concat(parts, ignore_index=True)
    df = df.astype(dict.fromkeys(CATEGORIES, "category"))
    df.to_parquet(path, index=False)
    return path


@pytest.fixture
def i80_file(tmp_path: Path) -> Path:
    return write_pairs(
        tmp_path / "i80.parquet",
        [
            pair_rows(47, 39, np.arange(500, 700)),
            pair_rows(39, 30, np.arange(450, 650), leader_class=3),
            # a gap of 20 frames splits both tracks
            pair_rows(60, 55, np.r_[np.arange(1000, 1100), np.arange(1120, 1200)], lane=3),
        ],
    )


def test_one_recording_per_pair_with_follower_and_leader(i80_file: Path) -> None:
    source = make_source("i80-carfollowing")
    df = source.load(i80_file)
    validate_track_table(df)
    assert sorted(df["recording"].unique()) == [
        "I80CF-39-30_p30", "I80CF-47-39_p30", "I80CF-60-55_p55",
    ]  # fmt: skip
    assert len(df) == 2 * (200 + 200 + 180) and source.report.rows_in == 580
    tracks = df.groupby("recording")["vehicle_id"].unique().map(sorted).to_dict()
    assert tracks["I80CF-47-39_p30"] == [3900, 4700]
    assert tracks["I80CF-60-55_p55"] == [5500, 5501, 6000, 6001]
    assert source.report.id_reuse_splits == 2
    assert list(recording_time_steps(df).values()) == pytest.approx([0.1] * 3)


def test_units_axes_and_centres(i80_file: Path) -> None:
    df = I80CarFollowingSource().load(i80_file)
    rec = df[df["recording"] == "I80CF-47-39_p30"]
    follower, leader = rec[rec["vehicle_id"] == 4700], rec[rec["vehicle_id"] == 3900]
    np.testing.assert_allclose(follower["t"], np.arange(500, 700) * 0.1)
    # local_y is the front bumper: the centre is half a length behind it (metres already)
    np.testing.assert_allclose(follower["x"].iloc[0], 20.0 - 4.5 / 2)
    np.testing.assert_allclose(leader["x"].iloc[0], 40.0 - 4.8 / 2)
    # y = -local_x (left positive); the leader's unknown lateral position is held at the
    # follower's median, so it moves straight along x
    t = np.arange(200) * 0.1
    np.testing.assert_allclose(follower["y"], -(5.2 + 0.1 * np.sin(t)))
    np.testing.assert_allclose(leader["y"], np.median(follower["y"]))
    np.testing.assert_allclose(leader[["vy", "ay", "heading"]], 0.0, atol=1e-9)
    np.testing.assert_allclose(follower["vx"], 10.0, atol=1e-6)  # derived from positions
    assert set(rec["lane_id"]) == {2}
    assert list(rec.groupby("vehicle_id")["length"].first()) == [4.8, 4.5]
    trucks = df[df["recording"] == "I80CF-39-30_p30"].groupby("vehicle_id")["vehicle_class"]
    assert trucks.first().to_dict() == {3000: "truck", 3900: "car"}


def test_platoons_are_components_named_by_their_smallest_id() -> None:
    assert platoons([(47, 39), (39, 30), (60, 55), (70, 47)]) == [30, 30, 55, 30]
    assert platoons([(5, 9), (9, 2), (8, 9)]) == [2, 2, 2]


@pytest.mark.parametrize(
    "name,follower",
    [
        ("I80CF-47-39_p30", [4700, 4701]),
        ("I80CF-47-39_p30~mirror", [4700, 4701]),
        ("I80CF-47-39_p30@250m", [4700, 4701]),
        ("US101-47-39", None),
        ("I80CF-4-39_p30", []),  # 47 // 100 is not 4: a track id is vehicle * 100 + k
    ],
)
def test_follower_track_ids_from_the_name(name: str, follower: list[int] | None) -> None:
    found = follower_track_ids(name, np.array([4700, 3900, 4701, 3901, 4700]))
    assert (found is None and follower is None) or list(found) == follower  # type: ignore[arg-type]


def test_bad_input(tmp_path: Path) -> None:
    good = pair_rows(47, 39, np.arange(500, 540))
    cases = {
        "missing column(s) preceding_local_y": good.drop(columns=["preceding_local_y"]),
        "no data rows": good.iloc[:0],
        "lane_id is not constant": good.assign(lane_id=["2"] * 20 + ["3"] * 20),
        "frame 510 repeats": good.assign(frame_id=np.r_[np.arange(500, 520), np.arange(510, 530)]),
        "non-numeric value in column v_class": good.assign(v_class="car"),
        "follows itself": good.assign(preceding="47"),
    }
    for message, df in cases.items():
        path = tmp_path / "bad.parquet"
        df.to_parquet(path, index=False)
        with pytest.raises(ValueError, match=re.escape(message)):
            I80CarFollowingSource().load(path)
