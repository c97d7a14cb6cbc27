"""NGSIM trajectories CSV: feet, front bumper, axes, 10 Hz, duplicates, id reuse, streaming."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.sources.ngsim import FT_TO_M, NGSIM_COLUMNS, NgsimSource
from citf_core.data.table import recording_time_steps


def ngsim_rows(
    vid: int,
    frames: range,
    lane: int,
    speed_ftps: float = 50.0,
    lateral_ft: float = 6.0,
    length_ft: float = 15.0,
    cls: int = 2,
) -> pd.DataFrame:
    f = np.asarray(frames)
    return pd.DataFrame(
        {"Vehicle_ID": vid, "Frame_ID": f, "Total_Frames": len(f),
         "Global_Time": 1118846980200 + 100 * f, "Local_X": lateral_ft,
         "Local_Y": 100.0 + speed_ftps * 0.1 * (f - f[0]),
         "Global_X": 6451000.0, "Global_Y": 1873000.0, "v_Length": length_ft, "v_Width": 6.0,
         "v_Class": cls, "v_Vel": speed_ftps, "v_Acc": 0.0, "Lane_ID": lane,
         "Preceding": 0, "Following": 0, "Space_Headway": 0.0, "Time_Headway": 0.0}
    )[list(NGSIM_COLUMNS)]  # fmt: skip


def write_csv(tmp_path: Path, parts: list[pd.DataFrame], name: str = "trajectories-0750am") -> Path:
    path = tmp_path / f"{name}.csv"
    pd.concat(parts, ignore_index=True).to_csv(path, index=False)
    return path


def test_units_axes_centre_and_time(tmp_path: Path) -> None:
    path = write_csv(tmp_path, [ngsim_rows(1, range(10, 40), lane=2)])
    df = NgsimSource().load(path)
    assert df["recording"].unique().tolist() == ["trajectories-0750am"]
    assert recording_time_steps(df) == {"trajectories-0750am": pytest.approx(0.1)}
    np.testing.assert_allclose(df["t"], np.arange(10, 40) * 0.1)
    length_m = 15.0 * FT_TO_M
    np.testing.assert_allclose(df["length"], length_m)
    np.testing.assert_allclose(df["width"], 6.0 * FT_TO_M)
    # centre = front bumper - half a length, longitudinal is +x, lateral Local_X is -y
    np.testing.assert_allclose(df["x"].iloc[0], 100.0 * FT_TO_M - length_m / 2)
    np.testing.assert_allclose(df["y"], -6.0 * FT_TO_M)
    np.testing.assert_allclose(df["vx"], 50.0 * FT_TO_M, rtol=1e-9)
    np.testing.assert_allclose(df["vy"], 0.0, atol=1e-9)
    np.testing.assert_allclose(df["heading"], 0.0, atol=1e-9)
    assert df["lane_id"].eq(2).all() and df["vehicle_class"].eq("car").all()


def test_duplicates_dropped_and_reused_ids_split(tmp_path: Path) -> None:
    first = ngsim_rows(5, range(0, 20), lane=1)
    again_after_gap = ngsim_rows(5, range(100, 130), lane=3, cls=3)  # same id, later
    overlapping = ngsim_rows(5, range(10, 25), lane=4, lateral_ft=40.0)  # other Total_Frames
    other = ngsim_rows(6, range(0, 20), lane=2)
    path = write_csv(tmp_path, [first, first.iloc[:4], again_after_gap, overlapping, other])
    source = NgsimSource()
    df = source.load(path)
    sizes = df.groupby("vehicle_id").size().to_dict()
    assert sizes == {500: 20, 501: 15, 502: 30, 600: 20}
    assert df.loc[df.vehicle_id == 502, "vehicle_class"].eq("truck").all()
    assert source.report.exact_duplicates_dropped == 4
    assert source.report.id_reuse_splits == 2
    assert source.report.tracks == 4


def test_streaming_in_buckets_matches_whole_file(tmp_path: Path) -> None:
    parts = [ngsim_rows(v, range(v, v + 40), lane=1 + v % 5) for v in range(1, 30)]
    shuffled = pd.concat(parts).sample(frac=1.0, random_state=1)  # any row order
    path = write_csv(tmp_path, [shuffled])
    small = NgsimSource(chunk_rows=97, bucket_bytes=4096)
    streamed = list(small.iter_tables(path))
    assert len(streamed) > 3  # several buckets really were used
    whole = NgsimSource().load(path)
    merged = pd.concat(streamed).sort_values(["vehicle_id", "t"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(merged, whole)


def test_missing_columns_are_named(tmp_path: Path) -> None:
    path = write_csv(tmp_path, [ngsim_rows(1, range(5), lane=1).drop(columns=["v_Width"])])
    with pytest.raises(ValueError, match="missing column\\(s\\) v_Width"):
        NgsimSource().load(path)
