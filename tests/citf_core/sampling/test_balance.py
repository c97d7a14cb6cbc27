"""Validation groups chosen by maneuver mix (labels only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from citf_core.sampling.balance import balanced_groups, label_counts


def write_labels(folder: Path, rows: dict[str, tuple[int, int]]) -> None:
    """A sample folder whose recordings 'rec-G_1' hold (steady, braking) windows."""
    (folder / "train").mkdir(parents=True)
    (folder / "manifest.json").write_text("{}")
    lat, lon, rec = [], [], []
    for group, (steady, braking) in rows.items():
        lat += [0] * (steady + braking)
        lon += [2] * steady + [1] * braking
        rec += [f"rec-{group}_1"] * (steady + braking)
    np.savez(
        folder / "train" / "shard-00000.npz",
        lateral=np.array(lat),
        longitudinal=np.array(lon),
        recording=np.array(rec),
    )


def test_counts_per_group_and_the_closest_mix_wins(tmp_path: Path) -> None:
    # Groups 4 + 5 hold 20% braking, the rest 20.6%; 2 + 3 (23% against 20%) is the
    # runner-up, and every other set in the share range is further off.
    rows = {"1": (400, 100), "2": (100, 0), "3": (0, 30), "4": (50, 10), "5": (30, 10)}
    write_labels(tmp_path, rows)
    counts = label_counts(tmp_path, r"rec-(\d+)_")
    assert counts["3"][1] == 30 and counts["1"][2] == 400 and counts["1"].sum() == 500
    choice = balanced_groups(counts, min_share=0.1, max_share=0.25)
    assert choice.groups == ("4", "5")
    assert choice.share == pytest.approx(100 / 730)
    assert choice.total_variation < 0.01


def test_excluded_groups_are_never_chosen_and_no_fit_is_an_error(tmp_path: Path) -> None:
    write_labels(tmp_path, {"1": (400, 100), "4": (50, 10), "5": (30, 10)})
    counts = label_counts(tmp_path, r"rec-(\d+)_")
    assert "4" not in balanced_groups(counts, exclude=["4"], min_share=0.05).groups
    with pytest.raises(ValueError, match="no set of at most 1 groups"):
        balanced_groups(counts, min_share=0.3, max_share=0.4, max_groups=1)
    with pytest.raises(ValueError, match="finds no group"):
        label_counts(tmp_path, r"zzz(\d)")
