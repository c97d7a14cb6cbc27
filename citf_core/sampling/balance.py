"""Choosing validation groups whose maneuver mix matches the training part's.

Real data sets come in few recordings, and speed changes cluster in some of them (on our
US-101 crops, 4 of 17 scene numbers hold most brake / accelerate windows). A validation
split drawn by scene number alone can miss them entirely, and then it selects checkpoints
for steady traffic. The rule here uses labels only, never a model's results: among all
sets of up to ``max_groups`` candidate groups holding between ``min_share`` and
``max_share`` of the candidate windows, take the one whose 9-class maneuver distribution
is closest, in total variation, to that of the remaining (training) groups.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from citf_core.sampling.pipeline import SplitRule

N_CLASSES = 9  # mode m = 3 * lateral + longitudinal


@dataclass(frozen=True)
class GroupChoice:
    """The chosen validation groups, their share of the windows and the TV distance."""

    groups: tuple[str, ...]
    share: float
    total_variation: float


def label_counts(
    samples_dir: Path, group_regex: str, splits: Iterable[str] = ("train", "val", "test")
) -> dict[str, np.ndarray]:
    """Per recording group, the (9,) count of maneuver classes over the shards of splits."""
    rule = SplitRule(by="recording", group_regex=group_regex)  # the sample maker's grouping
    counts: dict[str, np.ndarray] = {}
    for split in splits:
        for shard in sorted((samples_dir / split).glob("shard-*.npz")):
            with np.load(shard) as z:
                classes = 3 * z["lateral"].astype(np.int64) + z["longitudinal"].astype(np.int64)
                recordings = z["recording"]
            for recording in np.unique(recordings):
                try:
                    group = rule.group(str(recording))
                except ValueError:
                    raise ValueError(
                        f"group regex {group_regex!r} finds no group in {recording}"
                    ) from None
                row = counts.setdefault(group, np.zeros(N_CLASSES, np.int64))
                row += np.bincount(classes[recordings == recording], minlength=N_CLASSES)
    return counts


def _distribution(counts: np.ndarray) -> np.ndarray:
    return counts / max(int(counts.sum()), 1)


MAX_SETS = 2_000_000  # group sets balanced_groups tries (each a sum of a few count rows)


def balanced_groups(
    counts: Mapping[str, np.ndarray],
    exclude: Iterable[str] = (),
    min_share: float = 0.15,
    max_share: float = 0.25,
    max_groups: int = 3,
) -> GroupChoice:
    """The rule of the module doc; ties go to fewer groups, then to the sorted names."""
    if not 0 < min_share <= max_share < 1:
        raise ValueError("need 0 < min_share <= max_share < 1")
    excluded = set(exclude)
    candidates = sorted((g for g in counts if g not in excluded), key=_sort_key)
    sets = sum(math.comb(len(candidates), k) for k in range(1, max_groups + 1))
    if sets > MAX_SETS:
        raise ValueError(
            f"at most {max_groups} of {len(candidates)} groups is {sets:,} sets to try, "
            f"more than {MAX_SETS:,}: allow fewer groups"
        )
    total = sum((counts[g] for g in candidates), np.zeros(N_CLASSES, np.int64))
    best: GroupChoice | None = None
    for k in range(1, max_groups + 1):
        for combo in itertools.combinations(candidates, k):
            held = sum((counts[g] for g in combo), np.zeros(N_CLASSES, np.int64))
            share = float(held.sum() / max(int(total.sum()), 1))
            if not min_share <= share <= max_share:
                continue
            tv = 0.5 * float(np.abs(_distribution(held) - _distribution(total - held)).sum())
            if best is None or tv < best.total_variation - 1e-12:
                best = GroupChoice(combo, share, tv)
    if best is None:
        raise ValueError(
            f"no set of at most {max_groups} groups holds {min_share:.0%}-{max_share:.0%} "
            "of the windows; widen the share range or allow more groups"
        )
    return best


def _sort_key(group: str) -> tuple[int, str]:
    """Numeric groups in numeric order, then the others by name."""
    return (int(group), "") if group.isdigit() else (1 << 62, group)
