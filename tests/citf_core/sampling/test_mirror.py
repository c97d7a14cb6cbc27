"""A mirrored recording's windows are the mirror of the original's, and go to train only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.derived import derived_name
from citf_core.data.kinematics import fill_derived_kinematics
from citf_core.data.mirror import mirror_table
from citf_core.data.table import COLUMNS
from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig, make_samples
from citf_core.sampling.maker import SampleSet
from citf_core.sampling.maneuvers import ACCELERATE, BRAKE, KEEP, LEFT, RIGHT
from citf_core.sampling.pipeline import Derive, SplitRule, write_samples
from citf_core.sampling.recording import grid_recording_of_table
from citf_core.sampling.shards import SampleTensors, load_split

LANE_M = 3.5
# (start x m, lane, speed m/s, lane change at t s or None, to lane, acceleration m/s²)
VEHICLES = [
    (0.0, 2, 14.0, 10.0, 1, 0.0),  # left
    (25.0, 2, 13.0, 14.0, 3, 0.0),  # right
    (10.0, 1, 15.0, None, 1, -0.5),  # brakes to a stop at 30 s (never reverses)
    (120.0, 3, 4.0, None, 3, 1.0),  # accelerates
    (-20.0, 3, 14.0, 18.0, 2, 0.0),  # left
    (60.0, 1, 16.0, None, 1, 0.0),
]


def _scene(name: str = "scene") -> pd.DataFrame:
    """Six vehicles on three lanes for 30 s at 10 Hz with lane changes both ways."""
    t = np.round(np.arange(0.0, 30.0, 0.1), 6)
    parts = []
    for vid, (x0, lane, v, change_s, to, acc) in enumerate(VEHICLES):
        x = x0 + v * t + 0.5 * acc * t**2
        share = 0.0 if change_s is None else 1 / (1 + np.exp(-(t - change_s) * 2.0))
        y = -LANE_M * ((lane - 1) + (to - lane) * share)  # lane 1 leftmost: largest y
        lanes = np.where(share > 0.5, to, lane)
        parts.append(pd.DataFrame({
            "recording": name, "t": t, "vehicle_id": vid, "x": x, "y": y, "vx": 0.0,
            "vy": 0.0, "ax": 0.0, "ay": 0.0, "heading": 0.0, "length": 4.5, "width": 1.8,
            "lane_id": lanes, "vehicle_class": "car"}))  # fmt: skip
    df = pd.concat(parts, ignore_index=True)[list(COLUMNS)]
    df["lane_id"] = df["lane_id"].astype("Int64")
    return fill_derived_kinematics(df, 0.1)


def _samples(name: str, df: pd.DataFrame) -> SampleSet:
    rec = grid_recording_of_table(name, df, 0.2)
    sets = list(make_samples(rec, SamplerConfig(), FeatureConfig(), stride=2))
    fields = {}
    for f in ("future_xy_m", "future_mask", "lateral", "longitudinal", "vehicle_id", "t_s"):
        fields[f] = np.concatenate([getattr(s, f) for s in sets])
    inputs = {
        f: np.concatenate([getattr(s.inputs, f) for s in sets])
        for f in sets[0].inputs.__dataclass_fields__
    }
    # the windows of all frames together; the scene of the first frame only (not compared)
    inputs_of_all = type(sets[0].inputs)(**inputs)
    return SampleSet(inputs=inputs_of_all, scene=sets[0].scene, recording=name, **fields)


def test_mirrored_windows_are_the_mirror_of_the_original() -> None:
    df = _scene()
    orig = _samples("scene", df)
    mirr = _samples(derived_name("scene", "mirror"), mirror_table(df))
    assert {LEFT, RIGHT} <= set(orig.lateral) and {BRAKE, ACCELERATE} <= set(orig.longitudinal)
    # same targets at the same times, same neighbours in the same slots
    np.testing.assert_array_equal(mirr.vehicle_id, orig.vehicle_id)
    np.testing.assert_array_equal(mirr.t_s, orig.t_s)
    a, b = orig.inputs, mirr.inputs
    for f in ("agent_mask", "history_mask"):
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f))
    np.testing.assert_array_equal(mirr.future_mask, orig.future_mask)
    # target-frame kinematics x, y, vx, vy, ax, ay: the lateral components change sign
    sign = np.array([1, -1, 1, -1, 1, -1])
    np.testing.assert_allclose(b.kinematics, a.kinematics * sign, atol=1e-9)
    np.testing.assert_allclose(mirr.future_xy_m, orig.future_xy_m * [1, -1], atol=1e-9)
    np.testing.assert_allclose(b.origin_xy_m, a.origin_xy_m * [1, -1], atol=1e-12)
    np.testing.assert_allclose(np.sin(b.heading_rad), -np.sin(a.heading_rad), atol=1e-12)
    np.testing.assert_allclose(np.cos(b.heading_rad), np.cos(a.heading_rad), atol=1e-12)
    # labels: left and right swap, longitudinal ones stay
    swap = {KEEP: KEEP, LEFT: RIGHT, RIGHT: LEFT}
    np.testing.assert_array_equal(mirr.lateral, [swap[int(c)] for c in orig.lateral])
    np.testing.assert_array_equal(mirr.longitudinal, orig.longitudinal)
    # all 23 spec features depend on distances and dot products only: none changes sign
    assert np.abs(a.safety).max() > 0 and np.abs(a.behaviour).max() > 0
    np.testing.assert_allclose(b.safety, a.safety, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.behaviour, a.behaviour, rtol=1e-9, atol=1e-9)


def _write(tmp_path: Path, rule: SplitRule, mirror: bool = True) -> dict:
    recs = [(f"rec-{n}", _scene(f"rec-{n}")) for n in (1, 2, 3)]
    return write_samples(
        recs,
        tmp_path,
        SamplerConfig(),
        FeatureConfig(),
        rule,
        5,
        derive=Derive(("mirror",) if mirror else ()),
    )


def _keys(split: SampleTensors) -> set[tuple[str, int, float]]:
    """(recording, vehicle, time) of every window of a split."""
    t = split.tensors
    times = np.round(t["t_s"].numpy(), 3).tolist()
    return set(zip(split.recording.tolist(), t["vehicle_id"].tolist(), times, strict=True))


@pytest.mark.parametrize(
    "rule",
    [
        SplitRule(by="recording", group_regex=r"rec-(\d)", val_groups=("2",), test_groups=("3",)),
        SplitRule(),  # by track: each recording has tracks in several splits
        SplitRule(fraction=0.5),
    ],
)
def test_mirrored_windows_go_to_train_only(tmp_path: Path, rule: SplitRule) -> None:
    manifest = _write(tmp_path, rule)
    assert manifest["derived"]["mirror"]["enabled"] is True
    train = _keys(load_split(tmp_path, "train"))
    mirrored = {k for k in train if k[0].endswith("~mirror")}
    assert mirrored and len(mirrored) == manifest["derived"]["mirror"]["train_samples"]
    # every mirrored window is the twin of a training window of the original track
    assert {(r.removesuffix("~mirror"), v, t) for r, v, t in mirrored} == train - mirrored
    for split in ("val", "test"):
        keys = _keys(load_split(tmp_path, split)) if manifest["counts"][split] else set()
        assert not any(r.endswith("~mirror") for r, _, _ in keys)
    if rule.by == "recording":
        assert manifest["derived"]["mirror"]["recordings"] == ["rec-1~mirror"]


def test_without_mirror_the_manifest_says_so(tmp_path: Path) -> None:
    manifest = _write(tmp_path, SplitRule(), mirror=False)
    assert manifest["derived"]["mirror"] == {"enabled": False, "recordings": [], "train_samples": 0}
