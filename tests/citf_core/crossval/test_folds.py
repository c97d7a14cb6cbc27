"""Folds by recording group: every group in exactly one fold, neighbours together."""

from __future__ import annotations

import pytest

from citf_core.evaluation.folds import assign_folds, natural_key, recording_group


@pytest.mark.parametrize(("groups", "k"), [(16, 5), (13, 5), (5, 5), (40, 7)])
def test_every_group_is_in_exactly_one_fold_of_contiguous_neighbours(groups: int, k: int) -> None:
    names = [str(n) for n in range(1, groups + 1)]
    folds = assign_folds(reversed(names), k)
    assert sorted(folds, key=natural_key) == names  # every group once
    assert set(folds.values()) == set(range(k))  # no empty fold
    sizes = [list(folds.values()).count(i) for i in range(k)]
    assert max(sizes) - min(sizes) <= 1
    order = [folds[n] for n in names]  # natural order: "2" before "10"
    assert order == sorted(order)  # neighbouring scene numbers share a fold or adjoin


def test_too_few_groups_or_folds_are_refused() -> None:
    with pytest.raises(ValueError, match="cannot fill 5 folds"):
        assign_folds(["1", "2", "3"], 5)
    with pytest.raises(ValueError, match="at least 2 folds"):
        assign_folds(["1", "2", "3"], 1)


def test_group_of_a_recording_and_of_its_augmented_copy() -> None:
    regex = r"US101-(\d+)_"
    assert recording_group("USA_US101-12_3_T-1", regex) == "12"
    assert recording_group("USA_US101-12_3_T-1~mirror", regex) == "12"
    assert recording_group("scene-7", r"scene-\d+") == "scene-7"  # no group: the whole match
    with pytest.raises(ValueError, match="does not match"):
        recording_group("USA_Lanker-2_1_T-1", regex)
