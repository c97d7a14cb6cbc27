"""Calibration measures on tiny hand-made tables whose answers are known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from citf_core.data.calibration.headway import time_headways_s
from citf_core.data.calibration.lane_changes import measure_lane_changes
from citf_core.data.calibration.measures import measure_table, merge, summarise
from citf_core.data.calibration.oscillation import measure_swings
from citf_core.data.calibration.tracks import cut_into_pieces

DT = 0.1


def track(
    vid: int,
    x: np.ndarray,
    y: np.ndarray,
    lane: list[int | None] | None = None,
    heading: float = 0.0,
    length: float = 4.0,
    recording: str = "r",
) -> pd.DataFrame:
    """A track along ``heading`` (x, y in its own frame) with velocities from positions."""
    n = len(x)
    c, s = np.cos(heading), np.sin(heading)
    wx, wy = c * x - s * y, s * x + c * y
    vx, vy = np.gradient(wx, DT), np.gradient(wy, DT)
    ax, ay = np.gradient(vx, DT), np.gradient(vy, DT)
    return pd.DataFrame(
        {
            "recording": recording,
            "t": np.arange(n) * DT,
            "vehicle_id": vid,
            "x": wx,
            "y": wy,
            "vx": vx,
            "vy": vy,
            "ax": ax,
            "ay": ay,
            "heading": heading,
            "length": length,
            "width": 1.8,
            "lane_id": pd.array(lane if lane is not None else [1] * n, dtype="Int64"),
            "vehicle_class": "car",
        }
    )


def straight(
    vid: int, v_mps: float, x0: float, y0: float = 0.0, n: int = 50, **kw: object
) -> pd.DataFrame:
    t = np.arange(n) * DT
    return track(vid, x0 + v_mps * t, np.full(n, y0), **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("heading", [0.0, -0.72, 2.5])
def test_headway_is_front_to_front_gap_over_speed(heading: float) -> None:
    follower = straight(0, 20.0, 0.0, heading=heading)
    leader = straight(1, 20.0, 40.0, heading=heading, length=6.0)
    beside = straight(2, 20.0, 10.0, y0=3.5, lane=[2] * 50, heading=heading)  # other lane
    behind = straight(3, 20.0, -30.0, heading=heading)
    df = pd.concat([follower, leader, beside, behind], ignore_index=True)
    headways = time_headways_s(df.loc[df.t.round(3) == 1.0])
    # follower: (40 + (6 - 4) / 2) / 20; behind: (30 - 0) / 20 to the follower; beside and
    # leader have no leader in their lane
    np.testing.assert_allclose(sorted(headways), [1.5, 2.05])


def test_no_headway_for_a_stopped_follower_or_a_lone_vehicle() -> None:
    df = pd.concat([straight(0, 0.0, 0.0), straight(1, 0.0, 10.0)], ignore_index=True)
    assert len(time_headways_s(df)) == 0
    assert len(time_headways_s(straight(0, 20.0, 0.0))) == 0


def lane_change_track(duration_s: float, shift_m: float = 3.5, n: int = 100) -> pd.DataFrame:
    """20 m/s along x; from t = 3 s moves ``shift_m`` to the right (-y) at constant speed."""
    t = np.arange(n) * DT
    y = -np.clip((t - 3.0) / duration_s, 0, 1) * shift_m
    lane = [1 if yi > -shift_m / 2 else 2 for yi in y]
    return track(0, 20.0 * t, y, lane=lane)  # type: ignore[arg-type]


@pytest.mark.parametrize("duration_s", [2.0, 4.0])
def test_lane_change_duration_is_the_time_of_lateral_motion(duration_s: float) -> None:
    lcs = measure_lane_changes(lane_change_track(duration_s), DT)
    assert (lcs.lane_changes, lcs.renumberings, lcs.censored) == (1, 0, 0)
    # the 0.5 s average spreads an abrupt start and stop by up to 0.25 s each (less for
    # a smooth real lane change): the measure errs long by at most half a second
    assert duration_s <= lcs.durations_s[0] <= duration_s + 0.5


def test_lane_id_step_without_lateral_motion_is_a_renumbering() -> None:
    lane = [1] * 50 + [2] * 50
    lcs = measure_lane_changes(straight(0, 20.0, 0.0, n=100, lane=lane), DT)
    assert (lcs.lane_changes, lcs.renumberings) == (0, 1)


def test_a_turn_is_not_a_lane_change() -> None:
    t = np.arange(100) * DT
    angle = np.clip((t - 3) / 4, 0, 1) * np.pi / 2  # a 90 degree left turn over 4 s
    x, y = np.cumsum(10 * np.cos(angle)) * DT, np.cumsum(10 * np.sin(angle)) * DT
    df = track(0, x, y, lane=[1] * 50 + [3] * 50)
    df["heading"] = angle
    assert measure_lane_changes(df, DT).lane_changes == 0


def test_swings_of_a_sine_speed() -> None:
    t = np.arange(400) * DT  # 40 s, speed 10 +- 3 m/s with an 8 s period
    x = 10 * t - 3 * 8 / (2 * np.pi) * np.cos(2 * np.pi * t / 8)
    swings = measure_swings(track(0, x, np.zeros(400)), DT)
    assert np.median(swings.periods_s) == pytest.approx(8.0, abs=0.2)
    # peak to trough 6 m/s, a little less after the 1 s moving average
    assert np.median(swings.amplitudes_mps) == pytest.approx(6.0, rel=0.05)
    assert len(swings.amplitudes_mps) >= 8


def test_constant_speed_has_no_swings() -> None:
    assert len(measure_swings(straight(0, 15.0, 0.0, n=300), DT).amplitudes_mps) == 0


def test_cut_into_pieces_makes_one_vehicle_per_piece() -> None:
    pieces = cut_into_pieces(straight(7, 10.0, 0.0, n=250), 10.0)
    assert pieces.groupby("vehicle_id").size().tolist() == [100, 100, 50]


def test_measure_table_and_merge_add_up() -> None:
    df = pd.concat([straight(0, 20.0, 0.0), straight(1, 20.0, 40.0)], ignore_index=True)
    m = measure_table(df, every_s=0.5)
    assert m.rows == 100 and m.tracks == 2
    assert m.vehicle_km == pytest.approx(2 * 50 * DT * 20 / 1000)
    np.testing.assert_allclose(m.samples["speed_mps"], 20.0)
    assert len(m.samples["speed_mps"]) == 20  # every 0.5 s of 5 s, two vehicles
    both = merge([m, m])
    assert both.rows == 200 and len(both.samples["headway_s"]) == 2 * len(m.samples["headway_s"])
    summary = summarise(both)
    assert summary["distributions"]["speed_mps"]["p50"] == pytest.approx(20.0)  # type: ignore[index]
    assert summary["stopped_share"] == 0.0
