"""Smoothed and thinned copies of a canonical table."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from citf_core.data.augment import smooth_table, thin_table
from citf_core.data.table import COLUMNS, validate_track_table


def _tracks(seconds: float, noise_m: float = 0.0, n: int = 1) -> pd.DataFrame:
    """``n`` vehicles on a quadratic path at 10 Hz (x = 5 + 12 t + 0.4 t², y = 0.1 t²)."""
    t = np.round(np.arange(0.0, seconds, 0.1), 6)
    rng = np.random.default_rng(0)
    parts = []
    for vid in range(n):
        x = 5 + 12 * t + 0.4 * t**2 + rng.normal(0, noise_m, t.size)
        y = 0.1 * t**2 + 4.0 * vid + rng.normal(0, noise_m, t.size)
        parts.append(pd.DataFrame({
            "recording": "r", "t": t, "vehicle_id": vid, "x": x, "y": y, "vx": 0.0, "vy": 0.0,
            "ax": 0.0, "ay": 0.0, "heading": 0.3, "length": 4.5, "width": 1.8, "lane_id": 1,
            "vehicle_class": "car"}))  # fmt: skip
    df = pd.concat(parts, ignore_index=True)[list(COLUMNS)]
    df["lane_id"] = df["lane_id"].astype("Int64")
    return df


def test_a_quadratic_track_keeps_its_path_and_gets_its_exact_derivatives() -> None:
    df = _tracks(6.0)
    out = smooth_table(df)
    validate_track_table(out)
    t = out["t"].to_numpy()
    np.testing.assert_allclose(out["x"], df["x"], atol=1e-9)
    np.testing.assert_allclose(out["vx"], 12 + 0.8 * t, atol=1e-9)
    np.testing.assert_allclose(out["ax"], 0.8, atol=1e-9)
    np.testing.assert_allclose(out["vy"], 0.2 * t, atol=1e-9)
    # heading follows the fitted velocity
    np.testing.assert_allclose(out["heading"], np.arctan2(0.2 * t, 12 + 0.8 * t), atol=1e-9)


def test_noise_is_removed_and_short_tracks_are_kept_as_they_are() -> None:
    noisy = _tracks(8.0, noise_m=0.05)
    out = smooth_table(noisy)
    truth = 5 + 12 * out["t"] + 0.4 * out["t"] ** 2
    assert (out["x"] - truth).abs().mean() < 0.5 * (noisy["x"] - truth).abs().mean()
    assert out["ax"].std() < 0.5  # second differences of the raw track: ~10 m/s² of noise
    short = _tracks(1.5, noise_m=0.05)  # 15 rows, under the 2 s window
    pd.testing.assert_frame_equal(smooth_table(short), short)


def test_thinning_keeps_whole_tracks_by_a_fixed_draw() -> None:
    df = _tracks(1.0, n=400)
    kept = thin_table(df, 0.25)
    ids = set(kept["vehicle_id"])
    assert 70 < len(ids) < 130
    assert (kept.groupby("vehicle_id").size() == 10).all()  # every row of a kept track
    shuffled = df.sample(frac=1.0, random_state=1)
    assert set(thin_table(shuffled, 0.25)["vehicle_id"]) == ids  # not the order
    assert set(thin_table(df[df["vehicle_id"] < 200], 0.25)["vehicle_id"]) == {
        v for v in ids if v < 200
    }  # not the other tracks
    for keep in (0.0, 1.0, -0.5):
        with pytest.raises(ValueError, match=r"\(0, 1\)"):
            thin_table(df, keep)
