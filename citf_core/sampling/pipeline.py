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
from citf_core.data.augment import smooth_table, thin_table
from citf_core.data.derived import DERIVED_KINDS, derived_kind, derived_name, original_name
from citf_core.data.mirror import mirror_table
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
THIN_KEEP = 0.25  # share of a recording's vehicles a thinned copy keeps
SHORT_HISTORY_S = 1.0  # the least history a short-history window's target has been seen for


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
        """The group key of a recording; a derived copy is in its original's group."""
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

        A derived copy's track has the split of the original track.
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
    derived_recordings: dict[str, list[str]] = field(
        default_factory=lambda: {k: [] for k in DERIVED_KINDS}
    )
    derived_samples: dict[str, int] = field(default_factory=lambda: dict.fromkeys(DERIVED_KINDS, 0))

    def add(self, split: str, lat: np.ndarray, lon: np.ndarray, kind: str) -> None:
        """Count the windows of one scene routed to ``split`` (``kind``: "" or derived)."""
        self.samples[split] += int(lat.size)
        if kind:
            self.derived_samples[kind] += int(lat.size)
        for i, n in enumerate(np.bincount(lat, minlength=3)):
            self.lateral[split][i] += int(n)
        for i, n in enumerate(np.bincount(lon, minlength=3)):
            self.longitudinal[split][i] += int(n)


@dataclass(frozen=True)
class Derive:
    """Which derived copies of every recording to sample beside it, into train only:
    ``kinds`` of :data:`~citf_core.data.derived.DERIVED_KINDS`; a thinned copy keeps each
    vehicle with probability ``thin_keep``; the short-history copy samples the targets seen
    for at least ``short_history_s`` (and less than the history)."""

    kinds: tuple[str, ...] = ()
    thin_keep: float = THIN_KEEP
    short_history_s: float = SHORT_HISTORY_S

    def __post_init__(self) -> None:
        unknown = sorted(set(self.kinds) - set(DERIVED_KINDS))
        if unknown:
            raise ValueError(f"derived copies are among {list(DERIVED_KINDS)}, not {unknown}")
        if not 0 < self.thin_keep < 1:
            raise ValueError(f"the thinned copy's share must be in (0, 1), got {self.thin_keep}")
        if not self.short_history_s > 0:
            raise ValueError(f"the short history must be positive, got {self.short_history_s}")

    def short_history_steps(self, sampler: SamplerConfig) -> int:
        """Grid steps (current one included) of ``short_history_s`` on ``sampler``'s grid;
        ValueError unless that is at least 2 and shorter than the history."""
        steps = sampler.steps_of(self.short_history_s)
        if not 2 <= steps < sampler.history_steps:
            raise ValueError(
                f"the short history must be between {sampler.dt_s:g} s and "
                f"{sampler.history_s - sampler.dt_s:g} s, got {self.short_history_s:g} s"
            )
        return steps

    def table(self, df: pd.DataFrame, kind: str) -> pd.DataFrame:
        """The copy of ``kind`` of a canonical table (recordings not renamed)."""
        if kind == "mirror":
            return mirror_table(df)
        if kind == "smooth":
            return smooth_table(df)
        if kind == "thin":
            return thin_table(df, self.thin_keep)
        if kind == "short":
            return df
        raise ValueError(f"no table transform for derived copies of kind {kind!r}")


def write_samples(
    recordings: Iterable[tuple[str, pd.DataFrame]],
    out_dir: Path,
    sampler: SamplerConfig,
    features: FeatureConfig,
    rule: SplitRule,
    stride: int = 5,
    drop_frames: int | None = None,
    progress: Callable[[int], object] | None = None,
    derive: Derive | None = None,
) -> dict[str, Any]:
    """Write shards under ``out_dir/<split>/`` and ``out_dir/manifest.json``; return it.

    derive: also sample these derived copies of every recording, with only its training
    tracks as targets, into the training split.
    """
    derive = derive or Derive()
    short = derive.short_history_steps(sampler) if "short" in derive.kinds else None
    writers = {s: ShardWriter(out_dir, s) for s in SPLITS}
    counts = _Counts()
    for name, df in recordings:
        counts.recordings.append(name)
        recs = [grid_recording_of_table(name, df, sampler.dt_s)]
        for kind in derive.kinds:
            if copy := _derived_training_copy(name, df, sampler.dt_s, rule, derive, kind):
                counts.derived_recordings[kind].append(copy.name)
                recs.append(copy)
        for rec in recs:
            steps = short if derived_kind(rec.name) == "short" else None
            for samples in make_samples(
                rec, sampler, features, stride=stride, short_history_steps=steps
            ):
                _route(samples, rule, writers, counts, drop_frames, sampler.dt_s)
        if progress is not None:
            progress(1)
    for w in writers.values():
        w.flush()
    manifest = _manifest(sampler, features, rule, stride, drop_frames, counts, derive)
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _derived_training_copy(
    name: str, df: pd.DataFrame, dt_s: float, rule: SplitRule, derive: Derive, kind: str
) -> GridRecording | None:
    """The copy of ``kind`` on the grid, targets limited to the tracks split to train
    (None when there are none), so no derived window can reach val or test."""
    table = derive.table(df, kind)
    ids = np.unique(table["vehicle_id"].to_numpy(np.int64))
    train = np.array([v for v in ids if rule.split(name, int(v)) == "train"], dtype=np.int64)
    if not train.size:
        return None
    rec = grid_recording_of_table(derived_name(name, kind), table, dt_s)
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
    kind = derived_kind(samples.recording)
    if kind:  # the targets are training tracks already; this keeps it so
        splits[splits != "train"] = ""
    if rule.fraction < 1:  # a derived window is kept where its original is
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
            counts.add(split, samples.lateral[sel], samples.longitudinal[sel], kind)


def _manifest(
    sampler: SamplerConfig,
    features: FeatureConfig,
    rule: SplitRule,
    stride: int,
    drop_frames: int | None,
    counts: _Counts,
    derive: Derive,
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
        # the derived copies' windows are counted in "train" too
        "derived": {
            kind: {
                "enabled": kind in derive.kinds,
                "recordings": counts.derived_recordings[kind],
                "train_samples": counts.derived_samples[kind],
            }
            | ({"keep": derive.thin_keep} if kind == "thin" else {})
            | ({"min_history_s": derive.short_history_s} if kind == "short" else {})
            for kind in DERIVED_KINDS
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
