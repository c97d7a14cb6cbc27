"""The bootstrap over recordings: seeded, around its point estimate, narrower with more
recordings, paired ratios."""

from __future__ import annotations

import json

import numpy as np
import pytest

from citf_core.evaluation.accumulate import STAT_COLUMNS
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts

COL = {c: i for i, c in enumerate(STAT_COLUMNS)}


def _recordings(n: int, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    """(n, S) statistics of n recordings of 20-60 windows with errors of their own size."""
    rng = np.random.default_rng(seed)
    stats = np.zeros((n, len(STAT_COLUMNS)))
    for r in range(n):
        windows = rng.integers(20, 60)
        err = scale * rng.gamma(2.0, 1.0 + r % 3, size=windows)  # recordings differ
        for h in (1, 2, 3, 4, 5):
            stats[r, COL[f"sq_err_{h}s"]] = float(((h * err) ** 2).sum())
            stats[r, COL[f"seen_{h}s"]] = windows
        stats[r, COL["ade_m"]] = float(err.sum())
        stats[r, COL["fde_m"]] = float((5 * err).sum())
        stats[r, COL["targets"]] = windows
        for head in ("lateral", "longitudinal"):  # every window sure (bin 9), right 9 in 10
            stats[r, COL[f"{head}_bin9_n"]] = stats[r, COL[f"{head}_bin9_confidence"]] = windows
            stats[r, COL[f"{head}_bin9_correct"]] = 0.9 * windows
    return stats


def test_counts_take_every_draw_of_r_recordings_and_are_seeded() -> None:
    counts = draw_counts(7, 50, seed=3)
    assert counts.shape == (50, 7) and (counts.sum(axis=1) == 7).all()
    np.testing.assert_array_equal(counts, draw_counts(7, 50, seed=3))
    assert not np.array_equal(counts, draw_counts(7, 50, seed=4))


def test_interval_contains_the_point_estimate_and_shrinks_with_more_recordings() -> None:
    widths = []
    for n in (8, 80):
        stats = _recordings(n)
        report = bootstrap_report(stats, draw_counts(n, 1000, seed=0))
        for entry in (report["metrics"]["rmse_m"]["5"], report["metrics"]["ade_m"]):
            low, high = entry["ci"]
            assert low <= entry["value"] <= high
        ade = report["metrics"]["ade_m"]
        assert ade["value"] == pytest.approx(stats[:, COL["ade_m"]].sum() / stats[:, -1].sum())
        widths.append(ade["ci"][1] - ade["ci"][0])
    assert widths[1] < 0.6 * widths[0]


def test_same_seed_gives_the_same_report() -> None:
    stats = _recordings(12)
    a = bootstrap_report(stats, draw_counts(12, 500, seed=1))
    b = bootstrap_report(stats, draw_counts(12, 500, seed=1))
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)  # NaN-safe equality


def test_ratio_to_a_reference_is_paired_on_the_same_recordings() -> None:
    stats = _recordings(10)
    same = bootstrap_report(stats, draw_counts(10, 500, seed=0), reference=stats)
    assert same["ratio_to_reference"]["ade_m"] == {"value": 1.0, "ci": [1.0, 1.0]}
    scaled = stats.copy()
    scaled[:, COL["ade_m"]] *= 0.5  # a model with half the error on every recording
    half = bootstrap_report(scaled, draw_counts(10, 500, seed=0), reference=stats)
    assert half["ratio_to_reference"]["ade_m"]["ci"] == pytest.approx([0.5, 0.5])
