"""Splits, manifest and shards of ``write_samples``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from citf_core.data.table import COLUMNS
from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig
from citf_core.sampling.pipeline import Derive, SplitRule, write_samples
from citf_core.sampling.shards import load_split, split_of


def _table(name: str, n: int = 8, seconds: float = 16.0) -> pd.DataFrame:
    rows = []
    for v in range(n):
        for t in np.arange(0, seconds, 0.1):
            rows.append(
                (
                    name,
                    t,
                    v,
                    20.0 * v + 15 * t,
                    3.5 * (v % 2),
                    15.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    4.5,
                    1.8,
                    1 + v % 2,
                    "car",
                )
            )
    return pd.DataFrame(rows, columns=list(COLUMNS))


def test_split_hash_is_deterministic_and_balanced() -> None:
    splits = [split_of(f"rec/{i}") for i in range(5000)]
    assert splits == [split_of(f"rec/{i}") for i in range(5000)]
    share = {s: splits.count(s) / 5000 for s in ("train", "val", "test")}
    assert share["train"] == pytest.approx(0.7, abs=0.03) and share["test"] == pytest.approx(
        0.2, abs=0.03
    )


def test_explicit_groups_and_manifest(tmp_path: Path) -> None:
    recs = [(f"US101-{n}_1", _table(f"US101-{n}_1")) for n in (1, 2, 3)]
    rule = SplitRule(
        by="recording", group_regex=r"US101-(\d+)_", val_groups=("2",), test_groups=("3",)
    )
    manifest = write_samples(recs, tmp_path, SamplerConfig(), FeatureConfig(), rule, stride=5)
    on_disk = json.loads((tmp_path / "manifest.json").read_text())
    assert on_disk == manifest
    assert (
        manifest["counts"]["train"] == manifest["counts"]["val"] == manifest["counts"]["test"] > 0
    )
    assert sum(manifest["lateral"]["train"].values()) == manifest["counts"]["train"]
    test = load_split(tmp_path, "test")
    assert set(test.recording) == {"US101-3_1"} and len(test) == manifest["counts"]["test"]
    batch = test.batch(slice(0, 4))
    assert batch.size == 4 and batch.future_xy_m is not None


def test_track_split_never_puts_a_track_in_two_splits(tmp_path: Path) -> None:
    write_samples(
        [("a", _table("a", n=30))],
        tmp_path,
        SamplerConfig(),
        FeatureConfig(),
        SplitRule(),
        stride=2,
    )
    seen: dict[int, str] = {}
    for split in ("train", "val", "test"):
        if (tmp_path / split).exists() and list((tmp_path / split).glob("*.npz")):
            for v in load_split(tmp_path, split).tensors["vehicle_id"].tolist():
                assert seen.setdefault(v, split) == split


def test_fraction_keeps_a_share_of_training(tmp_path: Path) -> None:
    full = write_samples(
        [("a", _table("a"))],
        tmp_path / "f",
        SamplerConfig(),
        FeatureConfig(),
        SplitRule(),
        stride=1,
    )
    part = write_samples(
        [("a", _table("a"))],
        tmp_path / "p",
        SamplerConfig(),
        FeatureConfig(),
        SplitRule(fraction=0.25),
        stride=1,
    )
    assert part["counts"]["train"] == pytest.approx(0.25 * full["counts"]["train"], rel=0.3)
    assert part["counts"]["test"] == full["counts"]["test"]


def test_bad_rules_are_value_errors() -> None:
    with pytest.raises(ValueError):
        SplitRule(by="scene")
    with pytest.raises(ValueError):
        SplitRule(fraction=0)
    with pytest.raises(ValueError, match="does not match"):
        SplitRule(group_regex=r"X(\d)").group("abc")


def test_road_segments_keep_a_vehicle_in_one_split(tmp_path: Path) -> None:
    from citf_core.sampling.pipeline import road_segments

    df = _table("road", n=30, seconds=30.0)  # vehicles drive through several 100 m segments
    segments = list(road_segments("road", df, 100.0))
    assert len(segments) > 3 and all(name.startswith("road@") for name, _ in segments)
    write_samples(segments, tmp_path, SamplerConfig(), FeatureConfig(), SplitRule(), stride=5)
    seen: dict[int, str] = {}
    for split in ("train", "val", "test"):
        if list((tmp_path / split).glob("*.npz")):
            for v in load_split(tmp_path, split).tensors["vehicle_id"].tolist():
                assert seen.setdefault(v, split) == split


def test_split_none_puts_every_window_and_every_mirror_in_train(tmp_path: Path) -> None:
    recs = [(f"US101-{n}_1", _table(f"US101-{n}_1", n=3)) for n in (1, 2)]
    rule = SplitRule(by="none", group_regex=r"US101-(\d+)_")
    manifest = write_samples(
        recs, tmp_path, SamplerConfig(), FeatureConfig(), rule, stride=5, derive=Derive(("mirror",))
    )
    assert manifest["counts"]["val"] == manifest["counts"]["test"] == 0
    train = load_split(tmp_path, "train")
    names = set(train.recording.tolist())
    assert names == {"US101-1_1", "US101-2_1", "US101-1_1~mirror", "US101-2_1~mirror"}
    with pytest.raises(ValueError, match="no val/test groups"):
        SplitRule(by="none", test_groups=("1",))


def test_smoothed_and_thinned_copies_are_training_windows_of_training_tracks(
    tmp_path: Path,
) -> None:
    recs = [(f"rec-{n}", _table(f"rec-{n}", n=12)) for n in (1, 2)]
    rule = SplitRule(by="recording", group_regex=r"rec-(\d)", test_groups=("2",))
    derive = Derive(("smooth", "thin"), thin_keep=0.5)
    manifest = write_samples(
        recs, tmp_path, SamplerConfig(), FeatureConfig(), rule, stride=5, derive=derive
    )
    train, test = load_split(tmp_path, "train"), load_split(tmp_path, "test")
    assert set(test.recording.tolist()) == {"rec-2"}  # no copy is ever scored
    names = train.recording.tolist()
    assert set(names) == {"rec-1", "rec-1~smooth", "rec-1~thin"}
    ids = train.tensors["vehicle_id"].numpy()
    original = set(ids[[n == "rec-1" for n in names]].tolist())
    smoothed = ids[[n == "rec-1~smooth" for n in names]]
    thinned = set(ids[[n == "rec-1~thin" for n in names]].tolist())
    assert sorted(smoothed.tolist()) == sorted(ids[[n == "rec-1" for n in names]].tolist())
    assert thinned and thinned < original  # some tracks, not all of them
    derived = manifest["derived"]
    assert derived["smooth"]["train_samples"] == len(smoothed)
    assert derived["thin"] | {"recordings": None} == {
        "enabled": True, "recordings": None, "train_samples": names.count("rec-1~thin"),
        "keep": 0.5}  # fmt: skip
    assert derived["mirror"] == {"enabled": False, "recordings": [], "train_samples": 0}
    assert manifest["counts"]["train"] == len(names)
    with pytest.raises(ValueError, match="among"):
        Derive(("blur",))


def test_short_history_windows_are_training_windows_of_young_training_tracks(
    tmp_path: Path,
) -> None:
    tables = [
        df[(df["vehicle_id"] < 4) | (df["t"] >= 4.0)] for df in (_table("rec-1"), _table("rec-2"))
    ]
    # vehicles 4-7 enter 4 s in
    rule = SplitRule(by="recording", group_regex=r"rec-(\d)", test_groups=("2",))
    recs = zip(("rec-1", "rec-2"), tables, strict=True)
    derive = Derive(("short",), short_history_s=0.6)
    manifest = write_samples(
        recs, tmp_path, SamplerConfig(), FeatureConfig(), rule, stride=1, derive=derive
    )
    train, test = load_split(tmp_path, "train"), load_split(tmp_path, "test")
    assert set(test.recording.tolist()) == {"rec-2"}  # no short window is ever scored
    short = np.array([n == "rec-1~short" for n in train.recording.tolist()])
    t_s = train.tensors["t_s"].numpy()[short]
    ids = train.tensors["vehicle_id"].numpy()[short]
    # seen for 0.6 s (4 steps) to 2.8 s (15 steps): first at 0.6 s, or 4.6 s for late entries
    starts = np.where(ids >= 4, 4.0, 0.0)
    assert (t_s - starts >= 0.6 - 1e-9).all() and (t_s - starts <= 2.8 + 1e-9).all()
    assert {round(float(t), 1) for t in t_s[ids < 4]} == {
        round(0.6 + 0.2 * i, 1) for i in range(12)
    }
    assert manifest["derived"]["short"] == {
        "enabled": True, "recordings": ["rec-1~short"], "train_samples": int(short.sum()),
        "min_history_s": 0.6}  # fmt: skip
    with pytest.raises(ValueError, match="short history must be between"):
        Derive(("short",), short_history_s=3.0).short_history_steps(SamplerConfig())
    with pytest.raises(ValueError, match="positive"):
        Derive(("short",), short_history_s=0.0)
