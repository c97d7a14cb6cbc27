"""``citf data samples``: canonical track tables -> sharded samples with a manifest."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS
from citf_core.data.mirror import is_mirrored, mirror_table, mirrored_name, original_name
from citf_core.features import FEATURE_SCHEMA_VERSION, FeatureConfig
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.maker import SampleSet, make_samples
from citf_core.sampling.missing import drop_and_refill, drop_and_refill_scene
from citf_core.sampling.recording import GridRecording, grid_recording_of_table
from citf_core.sampling.shards import (
    SPLITS,
    ShardWriter,
    keep_fraction,
    sample_arrays,
    split_of,
    targets_only,
)

if TYPE_CHECKING:
    import pandas as pd

SAMPLES_SCHEMA_VERSION = 1
SEGMENT_MARK = "@"  # recording name of a road segment: "<recording>@<start>m"


@dataclass(frozen=True)
class SplitRule:
    """How samples are assigned to train / val / test.

    by: "track" (a vehicle track of a recording is never in two splits), "recording", or
    "none": every window in train, for ``citf cv``, which makes its own folds.
    group_regex: for "recording", the group key is the first capture group of this regex
    on the recording name (e.g. ``US101-(\\d+)_`` keeps scenes of one number together).
    val_groups / test_groups: explicit group keys (else a deterministic hash, 70/10/20).
    fraction: keep this share of the training samples (the limited-data experiment).
    """

    by: str = "track"
    group_regex: str | None = None
    val_groups: tuple[str, ...] = ()
    test_groups: tuple[str, ...] = ()
    fraction: float = 1.0

    def __post_init__(self) -> None:
        if self.by not in ("track", "recording", "none"):
            raise ValueError(f"split must be 'track', 'recording' or 'none', got {self.by!r}")
        if self.by == "none" and (self.val_groups or self.test_groups):
            raise ValueError("split 'none' puts every window in train: give no val/test groups")
        if not 0 < self.fraction <= 1:
            raise ValueError(f"fraction must be in (0, 1], got {self.fraction}")
        if self.group_regex is not None:
            try:
                re.compile(self.group_regex)
            except re.error as exc:
                raise ValueError(f"--group-regex is not a regular expression: {exc}") from None

    def group(self, recording: str) -> str:
        """The group key of a recording; a mirrored copy is in its original's group."""
        recording = original_name(recording)
        if self.group_regex is None:
            return recording
        match = re.search(self.group_regex, recording)
        if match is None:
            raise ValueError(
                f"recording {recording!r} does not match --group-regex {self.group_regex!r}"
            )
        return match.group(1) if match.groups() else match.group(0)

    def split(self, recording: str, vehicle_id: int) -> str:
        """The split of one track: explicit groups first, else a hash of group or track.

        A mirrored copy's track has the split of the original track.
        """
        recording = original_name(recording)
        group = self.group(recording)
        if self.by == "none":
            return "train"
        if group in self.test_groups:
            return "test"
        if group in self.val_groups:
            return "val"
        if self.val_groups or self.test_groups:
            return "train"
        # A road segment's tracks are pieces of the whole recording's: split them together.
        whole = recording.split(SEGMENT_MARK)[0]
        return split_of(group if self.by == "recording" else f"{whole}/{vehicle_id}")


def road_segments(
    name: str, df: pd.DataFrame, length_m: float
) -> Iterator[tuple[str, pd.DataFrame]]:
    """Cut a long road's recording into scenes of ``length_m`` along world x.

    A simulated highway of several km holds hundreds of vehicles at once, far more than an
    AV perceives; its centralities would describe the whole road. Each segment becomes a
    recording of its own (tracks are cut where they cross a boundary), which gives scenes
    of the size a perception stack reports.
    """
    index = np.floor(df["x"].to_numpy() / length_m).astype(np.int64)
    for seg in np.unique(index):
        yield f"{name}{SEGMENT_MARK}{int(seg) * length_m:.0f}m", df[index == seg]


@dataclass
class _Counts:
    samples: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SPLITS, 0))
    lateral: dict[str, list[int]] = field(default_factory=lambda: {s: [0, 0, 0] for s in SPLITS})
    longitudinal: dict[str, list[int]] = field(
        default_factory=lambda: {s: [0, 0, 0] for s in SPLITS}
    )
    recordings: list[str] = field(default_factory=list)
    mirrored_recordings: list[str] = field(default_factory=list)
    mirrored_samples: int = 0

    def add(self, split: str, lat: np.ndarray, lon: np.ndarray, mirrored: bool) -> None:
        self.samples[split] += int(lat.size)
        self.mirrored_samples += int(lat.size) if mirrored else 0
        for i, n in enumerate(np.bincount(lat, minlength=3)):
            self.lateral[split][i] += int(n)
        for i, n in enumerate(np.bincount(lon, minlength=3)):
            self.longitudinal[split][i] += int(n)


def write_samples(
    recordings: Iterable[tuple[str, pd.DataFrame]],
    out_dir: Path,
    sampler: SamplerConfig,
    features: FeatureConfig,
    rule: SplitRule,
    stride: int = 5,
    drop_frames: int | None = None,
    progress: Callable[[int], object] | None = None,
    mirror: bool = False,
) -> dict[str, Any]:
    """Write shards under ``out_dir/<split>/`` and ``out_dir/manifest.json``; return it.

    mirror: also sample a mirrored copy (:func:`citf_core.data.mirror.mirror_table`) of
    every recording, with only its training tracks as targets, into the training split.
    """
    writers = {s: ShardWriter(out_dir, s) for s in SPLITS}
    counts = _Counts()
    for name, df in recordings:
        counts.recordings.append(name)
        recs = [grid_recording_of_table(name, df, sampler.dt_s)]
        if mirror and (mirrored := _mirrored_training_copy(name, df, sampler.dt_s, rule)):
            counts.mirrored_recordings.append(mirrored.name)
            recs.append(mirrored)
        for rec in recs:
            for samples in make_samples(rec, sampler, features, stride=stride):
                _route(samples, rule, writers, counts, drop_frames, sampler.dt_s)
        if progress is not None:
            progress(1)
    for w in writers.values():
        w.flush()
    manifest = _manifest(sampler, features, rule, stride, drop_frames, counts, mirror)
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _mirrored_training_copy(
    name: str, df: pd.DataFrame, dt_s: float, rule: SplitRule
) -> GridRecording | None:
    """The mirrored recording on the grid, targets limited to the tracks split to train
    (None when there are none), so no mirrored window can reach val or test."""
    ids = np.unique(df["vehicle_id"].to_numpy(np.int64))
    train = np.array([v for v in ids if rule.split(name, int(v)) == "train"], dtype=np.int64)
    if not train.size:
        return None
    rec = grid_recording_of_table(mirrored_name(name), mirror_table(df), dt_s)
    if rec.target_ids is not None:  # a car-following pair: its follower only
        train = np.intersect1d(train, rec.target_ids)
    return replace(rec, target_ids=train)


def _route(
    samples: SampleSet,
    rule: SplitRule,
    writers: dict[str, ShardWriter],
    counts: _Counts,
    drop_frames: int | None,
    dt_s: float,
) -> None:
    if drop_frames:
        samples = replace(
            samples,
            inputs=drop_and_refill(samples.inputs, drop_frames, dt_s),
            scene=drop_and_refill_scene(samples.scene, drop_frames, dt_s),
        )
    arrays = sample_arrays(samples)
    splits = np.array([rule.split(samples.recording, int(v)) for v in samples.vehicle_id])
    mirrored = is_mirrored(samples.recording)
    if mirrored:  # the targets are training tracks already; this keeps it so
        splits[splits != "train"] = ""
    if rule.fraction < 1:  # a mirrored window is kept where its original is
        keys = [
            f"{original_name(samples.recording)}/{v}/{t:.3f}"
            for v, t in zip(samples.vehicle_id, samples.t_s, strict=True)
        ]
        dropped = np.array([not keep_fraction(k, rule.fraction) for k in keys])
        splits[(splits == "train") & dropped] = ""
    for split in SPLITS:
        sel = splits == split
        if sel.any():
            writers[split].add(targets_only(arrays, sel))
            counts.add(split, samples.lateral[sel], samples.longitudinal[sel], mirrored)


def _manifest(
    sampler: SamplerConfig,
    features: FeatureConfig,
    rule: SplitRule,
    stride: int,
    drop_frames: int | None,
    counts: _Counts,
    mirror: bool,
) -> dict[str, Any]:
    return {
        "samples_schema_version": SAMPLES_SCHEMA_VERSION,
        "feature_schema_version": FEATURE_SCHEMA_VERSION,
        "features": features.to_dict(),
        "sampler": sampler.to_dict(),
        "stride": stride,
        "drop_frames": drop_frames,
        "split": rule.__dict__
        | {"val_groups": list(rule.val_groups), "test_groups": list(rule.test_groups)},
        "recordings": counts.recordings,
        # the mirrored copies' windows are counted in "train" too
        "mirror": {
            "enabled": mirror,
            "recordings": counts.mirrored_recordings,
            "train_samples": counts.mirrored_samples,
        },
        "counts": counts.samples,
        "lateral": {
            s: dict(zip(LATERAL_MANEUVERS, c, strict=True)) for s, c in counts.lateral.items()
        },
        "longitudinal": {
            s: dict(zip(LONGITUDINAL_MANEUVERS, c, strict=True))
            for s, c in counts.longitudinal.items()
        },
    }
