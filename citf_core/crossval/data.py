"""The windows of each domain with their recording group and fold."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from citf_core.crossval.protocol import Domain
from citf_core.data.derived import derived_kind
from citf_core.evaluation.folds import assign_folds, recording_group
from citf_core.sampling.shards import SampleTensors, load_all_splits
from citf_core.training.run import check_same_windows, concat, read_samples_manifest


def subset(samples: SampleTensors, index: np.ndarray) -> SampleTensors:
    """The windows ``index`` (int array) of ``samples``."""
    return samples.select(torch.from_numpy(np.asarray(index, dtype=np.int64)))


def read_manifests(folders: Iterable[Path]) -> dict[str, Any]:
    """The first manifest of ``folders``, after checking all were cut alike."""
    manifests = {str(f): read_samples_manifest(f) for f in folders}
    check_same_windows(manifests)
    return next(iter(manifests.values()))


@dataclass(frozen=True)
class DomainData:
    """All windows of one domain. fold: (W,) the fold of each window's group; group: (W,)
    that group; derived: (W,) the kind of derived copy of each window's recording, "" for
    originals (a derived copy is trained on with its group, never scored)."""

    name: str
    samples: SampleTensors
    fold: np.ndarray
    group: np.ndarray
    derived: np.ndarray
    groups_of_fold: dict[int, list[str]]

    def windows(
        self, folds: Iterable[int], derived: Iterable[str] = (), share: float = 1.0, seed: int = 0
    ) -> np.ndarray:
        """Indices of the original windows in ``folds`` and of their copies of the kinds
        ``derived``; with ``share`` < 1 only those of :func:`share_of_groups` of the
        folds' groups."""
        folds = list(folds)
        chosen = np.isin(self.fold, folds) & np.isin(self.derived, ["", *derived])
        if share < 1:
            groups = sorted(g for f in folds for g in self.groups_of_fold[f])
            chosen &= np.isin(self.group, share_of_groups(groups, share, seed))
        return np.flatnonzero(chosen)


def share_of_groups(groups: list[str], share: float, seed: int) -> list[str]:
    """ceil(share * n) of the n ``groups``, drawn without replacement by ``seed``: whole
    recording groups, since windows of one group share most of their data."""
    count = min(len(groups), max(1, math.ceil(share * len(groups) - 1e-9)))
    pick = np.random.default_rng(seed).choice(len(groups), size=count, replace=False)
    return sorted(groups[i] for i in pick)


def load_domain(domain: Domain, k: int) -> DomainData:
    """The domain's windows with their folds; ValueError if a recording matches no group
    or the groups cannot fill k folds."""
    for folder in domain.samples:
        if not folder.is_dir():
            raise ValueError(f"domain {domain.name}: samples folder {folder} does not exist")
    samples = concat([load_all_splits(f) for f in domain.samples])
    names = np.unique(samples.recording)
    try:
        group = {str(r): recording_group(str(r), domain.group_regex) for r in names}
    except ValueError as exc:
        raise ValueError(f"domain {domain.name}: {exc}") from None
    originals = {group[str(r)] for r in names if not derived_kind(str(r))}
    try:
        fold_of = assign_folds(originals, k)
    except ValueError as exc:
        raise ValueError(f"domain {domain.name}: {exc}") from None
    orphans = sorted({g for g in group.values() if g not in fold_of})
    if orphans:
        raise ValueError(
            f"domain {domain.name}: augmented recordings of groups {orphans} "
            "have no original in the data"
        )
    fold_of_recording = {r: fold_of[g] for r, g in group.items()}
    fold = np.array([fold_of_recording[str(r)] for r in samples.recording], dtype=np.int64)
    kind_of = {str(r): derived_kind(str(r)) for r in names}
    derived = np.array([kind_of[str(r)] for r in samples.recording])
    group_of_window = np.array([group[str(r)] for r in samples.recording])
    groups_of_fold: dict[int, list[str]] = {i: [] for i in range(k)}
    for g, i in fold_of.items():
        groups_of_fold[i].append(g)
    return DomainData(domain.name, samples, fold, group_of_window, derived, groups_of_fold)
