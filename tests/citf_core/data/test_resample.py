"""Resampling a table, e.g. highD's 25 Hz to 10 Hz."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from citf_core.data.resample import resample_track_table
from citf_core.data.table import recording_time_steps, validate_track_table


def track_25hz(n: int = 51, lane_change_at: int = 30) -> pd.DataFrame:
    t = np.arange(1, n + 1) / 25.0  # highD frames start at 1
    return pd.DataFrame(
        {"recording": "h", "t": t, "vehicle_id": 7, "x": 30.0 * t, "y": 0.5 * t,
         "vx": 30.0, "vy": 0.5, "ax": 0.0, "ay": 0.0,
         "heading": np.linspace(3.1, 3.3, n),  # crosses pi: must not swing through 0
         "length": 4.0, "width": 2.0,
         "lane_id": pd.array([2 if k < lane_change_at else 3 for k in range(n)], dtype="Int64"),
         "vehicle_class": "car"}
    )  # fmt: skip


def test_linear_motion_lands_on_the_10hz_grid() -> None:
    out = resample_track_table(track_25hz(), 10.0)
    validate_track_table(out)
    assert recording_time_steps(out) == {"h": pytest.approx(0.1)}
    np.testing.assert_allclose(out["t"], np.arange(1, 21) / 10.0)
    np.testing.assert_allclose(out["x"], 30.0 * out["t"])
    expected = 3.1 + 0.2 * (out["t"].to_numpy() * 25.0 - 1.0) / 50.0
    np.testing.assert_allclose(np.unwrap(out["heading"]), expected, atol=1e-9)
    assert (np.abs(out["heading"]) > 2.9).all()  # near pi, never through 0


def test_lane_is_taken_from_the_latest_sample() -> None:
    out = resample_track_table(track_25hz(), 10.0)
    # source sample 30 (0-based) is at t = 31/25 = 1.24 s: lane 3 from t = 1.3 s on
    assert out.loc[out["t"] < 1.24, "lane_id"].eq(2).all()
    assert out.loc[out["t"] > 1.24, "lane_id"].eq(3).all()


def test_rejects_non_positive_rate() -> None:
    with pytest.raises(ValueError, match="hz must be positive"):
        resample_track_table(track_25hz(), 0.0)
