"""SUMO FCD: angle convention, front bumper to centre, ids, empty steps, streaming."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.sources.sumo_fcd import SumoFcdSource, read_vtype_sizes

SIZES = {"car_normal": (5.0, 1.8), "truck": (12.0, 2.5)}


def fcd_rows(
    vid: str,
    times: np.ndarray,
    x0: float,
    y0: float,
    angle_deg: float,
    speed: float,
    vtype: str = "car_normal",
    lane: str = "pre_drop_1",
) -> pd.DataFrame:
    h = np.pi / 2 - np.radians(angle_deg)
    d = speed * (times - times[0])
    return pd.DataFrame(
        {"timestep_time": times, "vehicle_id": vid, "vehicle_x": x0 + d * np.cos(h),
         "vehicle_y": y0 + d * np.sin(h), "vehicle_angle": angle_deg, "vehicle_type": vtype,
         "vehicle_speed": speed, "vehicle_pos": d, "vehicle_lane": lane, "vehicle_edge": "",
         "vehicle_slope": 0.0, "vehicle_acceleration": 0.5}
    )  # fmt: skip


def sample_fcd() -> pd.DataFrame:
    t = np.round(np.arange(0, 3.0, 0.1), 1)
    east = fcd_rows("main.0", t, 100.0, 0.0, 90.0, 20.0)
    north = fcd_rows("ramp.3", t[5:25], 0.0, 50.0, 0.0, 10.0, "truck", ":merge_0_0")
    teleport = fcd_rows("main.9", np.r_[t[:5], t[15:]], 0.0, 5.0, 90.0, 1.0)
    empty = pd.DataFrame({"timestep_time": [3.0]})  # SUMO writes empty time steps like this
    fcd = pd.concat([east, north, teleport, empty], ignore_index=True)
    return fcd.sort_values("timestep_time", kind="stable").reset_index(drop=True)


def test_angle_centre_and_ids(tmp_path: Path) -> None:
    path = tmp_path / "fcd.parquet"
    sample_fcd().to_parquet(path)
    source = SumoFcdSource(SIZES, {"pre_drop_1": 3})
    df = source.load(path)
    east = df[df.vehicle_class == "car_normal"].groupby("vehicle_id").filter(lambda g: len(g) == 30)
    np.testing.assert_allclose(east["heading"], 0.0, atol=1e-12)  # 90 deg = east = +x
    np.testing.assert_allclose(east["x"].iloc[0], 100.0 - 2.5)  # 5 m car, front at 100
    np.testing.assert_allclose(east["vx"], 20.0)
    np.testing.assert_allclose(east["ax"], 0.5)
    assert east["lane_id"].eq(3).all()
    north = df[df.vehicle_class == "truck"]
    np.testing.assert_allclose(north["heading"], np.pi / 2)  # 0 deg = north = +y
    np.testing.assert_allclose(north["y"].iloc[0], 50.0 - 6.0)
    np.testing.assert_allclose(north["vy"], 10.0)
    assert north["lane_id"].isna().all()  # internal junction lane
    # main.9 left and came back: two gap-free tracks, 4 tracks in all
    assert df["vehicle_id"].nunique() == 4
    assert sorted(df.groupby("vehicle_id").size()) == [5, 15, 20, 30]


def test_csv_with_semicolons_and_small_batches_match_parquet(tmp_path: Path) -> None:
    fcd = sample_fcd()
    fcd.to_parquet(tmp_path / "fcd.parquet")
    fcd.to_csv(tmp_path / "fcd.csv", sep=";", index=False)
    whole = SumoFcdSource(SIZES).load(tmp_path / "fcd.parquet")
    streamed = SumoFcdSource(SIZES, batch_rows=7)
    chunks = list(streamed.iter_tables(tmp_path / "fcd.csv"))
    assert len(chunks) >= 2
    merged = pd.concat(chunks, ignore_index=True)
    cols = ["t", "x", "y", "heading", "vehicle_class"]
    key = ["vehicle_class", "t", "x"]
    pd.testing.assert_frame_equal(
        merged[cols].sort_values(key).reset_index(drop=True),
        whole[cols].sort_values(key).reset_index(drop=True),
    )


def test_unknown_vtype_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "fcd.parquet"
    sample_fcd().to_parquet(path)
    with pytest.raises(ValueError, match="no length/width for SUMO vType\\(s\\) truck"):
        SumoFcdSource({"car_normal": (5.0, 1.8)}).load(path)


def test_vtype_sizes_from_route_file(tmp_path: Path) -> None:
    routes = tmp_path / "r.rou.xml"
    routes.write_text('<routes><vType id="a" length="4.2" width="1.7"/><vType id="b"/></routes>')
    sizes = read_vtype_sizes(routes)
    assert sizes["a"] == (4.2, 1.7) and sizes["b"] == (5.0, 1.8)
