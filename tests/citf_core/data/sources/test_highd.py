"""highD: box corner to centre, y axis flipped, both directions, lane renumbering, 25 Hz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.sources.highd import HighdSource
from citf_core.data.table import recording_time_steps

UPPER = "8.5;12.2;15.9;19.6"  # 3 upper lanes (image y grows downwards)
LOWER = "24.1;27.8;31.5;35.2"  # 3 lower lanes


def track(vid: int, frames: range, x0: float, vx: float, y: float, lane: int) -> pd.DataFrame:
    f = np.asarray(frames)
    zeros = np.zeros(len(f))
    return pd.DataFrame(
        {"frame": f, "id": vid, "x": x0 + vx * (f - f[0]) / 25.0, "y": y, "width": 4.5,
         "height": 1.9, "xVelocity": vx, "yVelocity": 0.3, "xAcceleration": 0.2,
         "yAcceleration": -0.1, "frontSightDistance": 100.0, "backSightDistance": 100.0,
         "dhw": zeros, "thw": zeros, "ttc": zeros, "precedingXVelocity": zeros,
         "precedingId": 0, "followingId": 0, "leftPrecedingId": 0, "leftAlongsideId": 0,
         "leftFollowingId": 0, "rightPrecedingId": 0, "rightAlongsideId": 0,
         "rightFollowingId": 0, "laneId": lane}
    )  # fmt: skip


def write_recording(tmp_path: Path) -> Path:
    tracks = pd.concat(
        [track(1, range(1, 51), 300.0, -30.0, 16.5, lane=4),  # direction 1, next to median
         track(2, range(10, 60), 50.0, 25.0, 28.5, lane=8)],  # direction 2, outermost
        ignore_index=True,
    )  # fmt: skip
    tracks.to_csv(tmp_path / "01_tracks.csv", index=False)
    meta = pd.DataFrame(
        {"id": [1, 2], "width": 4.5, "height": 1.9, "initialFrame": [1, 10],
         "finalFrame": [50, 59], "numFrames": 50, "class": ["Car", "Truck"],
         "drivingDirection": [1, 2], "traveledDistance": 60.0, "minXVelocity": 0.0,
         "maxXVelocity": 0.0, "meanXVelocity": 0.0, "minDHW": -1, "minTHW": -1,
         "minTTC": -1, "numLaneChanges": 0}
    )  # fmt: skip
    meta.to_csv(tmp_path / "01_tracksMeta.csv", index=False)
    rec = pd.DataFrame(
        {"id": [1], "frameRate": [25], "locationId": [2], "speedLimit": [-1.0],
         "month": ["09.2017"], "weekDay": ["Tue"], "startTime": ["08:38"],
         "duration": [2.0], "totalDrivenDistance": [1.0], "totalDrivenTime": [1.0],
         "numVehicles": [2], "numCars": [1], "numTrucks": [1],
         "upperLaneMarkings": [UPPER], "lowerLaneMarkings": [LOWER]}
    )  # fmt: skip
    rec.to_csv(tmp_path / "01_recordingMeta.csv", index=False)
    return tmp_path / "01_tracks.csv"


def test_centre_axes_directions_and_lanes(tmp_path: Path) -> None:
    df = HighdSource().load(write_recording(tmp_path))
    assert recording_time_steps(df) == {"highd_01": pytest.approx(0.04)}
    left = df[df.vehicle_id == 1]
    right = df[df.vehicle_id == 2]
    np.testing.assert_allclose(left["t"].iloc[0], 1 / 25.0)
    np.testing.assert_allclose(left["x"].iloc[0], 300.0 + 4.5 / 2)
    np.testing.assert_allclose(left["y"], -(16.5 + 1.9 / 2))  # y up
    np.testing.assert_allclose(left["vy"], -0.3)
    np.testing.assert_allclose(left["ay"], 0.1)
    np.testing.assert_allclose(left["heading"], np.arctan2(-0.3, -30.0))  # ~pi
    np.testing.assert_allclose(right["heading"], np.arctan2(-0.3, 25.0))  # ~0
    np.testing.assert_allclose(df["length"], 4.5)
    np.testing.assert_allclose(df["width"], 1.9)
    assert left["lane_id"].eq(1).all()  # laneId 4: upper lane next to the median
    assert right["lane_id"].eq(3).all()  # laneId 8: lower lane farthest from the median
    assert set(df["vehicle_class"]) == {"car", "truck"}


def test_lane_of_the_wrong_road_is_refused(tmp_path: Path) -> None:
    path = write_recording(tmp_path)
    tracks = pd.read_csv(path)
    tracks.loc[tracks.id == 1, "laneId"] = 7
    tracks.to_csv(path, index=False)
    with pytest.raises(ValueError, match="laneId 7 is not a lane of drivingDirection 1"):
        HighdSource().load(path)


def test_missing_meta_file_is_named(tmp_path: Path) -> None:
    path = write_recording(tmp_path)
    (tmp_path / "01_recordingMeta.csv").unlink()
    with pytest.raises(ValueError, match=r"01_recordingMeta\.csv: highD file not found"):
        HighdSource().load(path)
