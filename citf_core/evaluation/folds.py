"""Cross-validation folds by recording group.

A group is what a regex captures from a recording name (the scene number N of
``USA_US101-N_M_T-1``), so the sub-scenes of one scene, which share vehicles and minutes
of traffic, never sit on both sides of a split. Folds are contiguous runs of groups in
natural order, so neighbouring scene numbers (neighbouring minutes) stay together too.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

import numpy as np

from citf_core.data.derived import original_name


def natural_key(text: str) -> tuple[tuple[int, int | str], ...]:
    """Sort key that orders '2' before '10' (digit runs compare as numbers)."""
    parts = re.split(r"(\d+)", text)
    return tuple((0, int(p)) if p.isdigit() else (1, p) for p in parts if p)


def recording_group(recording: str, group_regex: str) -> str:
    """The group of a recording: the regex's first capture group (or whole match) on the
    name of the recording it derives from; ValueError if it does not match."""
    original = original_name(recording)
    match = re.search(group_regex, original)
    if match is None:
        raise ValueError(f"recording {original!r} does not match the group regex {group_regex!r}")
    return match.group(1) if match.groups() else match.group(0)


def assign_folds(groups: Iterable[str], k: int) -> dict[str, int]:
    """Fold index (0..k-1) of every distinct group: k contiguous runs in natural order,
    their sizes differing by at most one group."""
    if k < 2:
        raise ValueError(f"cross-validation needs at least 2 folds, got {k}")
    ordered = sorted(set(groups), key=natural_key)
    if len(ordered) < k:
        raise ValueError(
            f"{len(ordered)} recording groups cannot fill {k} folds (every fold needs one)"
        )
    chunks = np.array_split(np.arange(len(ordered)), k)
    return {ordered[i]: fold for fold, chunk in enumerate(chunks) for i in chunk}
