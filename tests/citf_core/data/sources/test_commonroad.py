"""CommonRoad: a real NGSIM US-101 scene from ../shared/data, lanes from the lanelets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from citf_core.data.sources.commonroad import CommonRoadSource, lanelet_lane_indices
from citf_core.data.table import recording_time_steps

# tests/citf_core/data/sources/ -> repository root is parents[4]
SHARED = Path(__file__).resolve().parents[4] / ".." / "shared" / "data"
SCENE = SHARED / "ngsim-us101-commonroad" / "USA_US101-10_1_T-1.xml"
needs_scene = pytest.mark.skipif(
    not SCENE.exists(), reason=f"real US-101 CommonRoad scene not found at {SCENE}"
)


@needs_scene
def test_real_us101_scene_converts() -> None:
    source = CommonRoadSource()
    df = source.load(SCENE)
    assert df["recording"].unique().tolist() == ["USA_US101-10_1_T-1"]
    assert recording_time_steps(df) == {"USA_US101-10_1_T-1": pytest.approx(0.1)}
    assert len(df) == 2840 and df["vehicle_id"].nunique() == 44
    speed = np.hypot(df["vx"], df["vy"])
    assert speed.min() >= 0.0 and speed.max() < 25.0  # congested US-101, m/s
    # velocity is along the orientation, and agrees with the positions' motion
    first = df[df.vehicle_id == df.vehicle_id.iloc[0]]
    step = np.hypot(np.diff(first["x"]), np.diff(first["y"])) / 0.1
    np.testing.assert_allclose(step, speed[first.index[:-1]], atol=0.5)
    assert df["lane_id"].notna().mean() > 0.99
    assert set(df["lane_id"].dropna().unique()) <= set(range(1, 7))
    assert source.report.short_tracks_dropped == 0


@needs_scene
def test_lanes_are_counted_from_the_left() -> None:
    from commonroad.common.file_reader import CommonRoadFileReader

    scenario, _ = CommonRoadFileReader(str(SCENE)).open()
    lanes = lanelet_lane_indices(scenario.lanelet_network)
    by_id = {ll.lanelet_id: ll for ll in scenario.lanelet_network.lanelets}
    for lid, lane in lanes.items():
        right = by_id[lid].adj_right
        if right is not None and by_id[lid].adj_right_same_direction:
            assert lanes[right] == lane + 1
    assert len(lanes) == len(by_id)  # the on-ramp inherits its successor's lane


@needs_scene
def test_set_based_scene_has_no_tracks() -> None:
    scene = SCENE.with_name("USA_US101-2_2_S-1.xml")
    if not scene.exists():
        pytest.skip(f"{scene} not found")
    source = CommonRoadSource()
    assert len(source.load(scene)) == 0
    assert source.report.short_tracks_dropped == 39


def test_unreadable_file_is_a_value_error(tmp_path: Path) -> None:
    bad = tmp_path / "broken.xml"
    bad.write_text("<commonRoad>")
    with pytest.raises(ValueError, match="not a readable CommonRoad scenario"):
        CommonRoadSource().load(bad)


def test_a_track_keeps_its_lanelet_where_lanelets_overlap() -> None:
    from citf_core.data.sources.commonroad import match_lanelet

    follows = {1: {1, 2}, 2: {2, 3}, 5: {5}, 7: {7}}
    assert match_lanelet([7, 1], 1, follows) == 1  # still on its lanelet
    assert match_lanelet([5, 2, 7], 1, follows) == 2  # into its successor, not a crossing one
    assert match_lanelet([5, 7], 1, follows) == 5  # nothing reachable: the first found
    assert match_lanelet([5, 7], None, follows) == 5  # the track's first row
    assert match_lanelet([], 1, follows) is None  # off the map
