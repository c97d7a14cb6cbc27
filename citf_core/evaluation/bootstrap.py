"""Confidence intervals by a bootstrap over independent units (recordings or groups of them).

Windows of one vehicle, and vehicles of one scene, are not independent, so the unit that
is resampled is a recording (``citf cv`` passes recording groups, whose sub-scenes share
traffic): each draw takes R units with replacement and recomputes every metric from the
drawn units' summed statistics (:mod:`accumulate`). A ratio to a reference model (CV) is
taken within each draw, on the same windows (a paired interval).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from citf_core.evaluation.accumulate import metrics_of_sums, report_of_sums


def draw_counts(recordings: int, draws: int, seed: int) -> np.ndarray:
    """(draws, recordings) how often each recording is taken in each draw."""
    if recordings < 1 or draws < 1:
        raise ValueError("a bootstrap needs at least one recording and one draw")
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, recordings, size=(draws, recordings))
    counts = np.zeros((draws, recordings), dtype=np.float64)
    np.add.at(counts, (np.arange(draws)[:, None], picks), 1.0)
    return counts


def _interval(values: np.ndarray, level: float) -> list[float | None]:
    finite = values[np.isfinite(values)]
    if not finite.size:
        return [None, None]
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(finite, [tail, 100 - tail])
    return [float(low), float(high)]


def _with_intervals(point: Any, draws: Any, level: float) -> Any:
    if isinstance(point, dict):
        return {k: _with_intervals(point[k], draws[k], level) for k in point}
    value = float(point)
    return {"value": value if np.isfinite(value) else None, "ci": _interval(draws, level)}


def bootstrap_report(
    stats: np.ndarray,
    counts: np.ndarray,
    level: float = 0.9,
    reference: np.ndarray | None = None,
) -> dict[str, Any]:
    """Metrics with intervals of per-recording statistics ``stats`` (R, S).

    counts: (D, R) from :func:`draw_counts`. reference: (R, S) another model's statistics
    on the same windows; adds ``ratio_to_reference`` (this model's metric over its).
    Every metric is {"value": point estimate on all recordings, "ci": [low, high]}.
    """
    total = stats.sum(axis=0)
    report = report_of_sums(total)
    point = metrics_of_sums(total)
    drawn = metrics_of_sums(counts @ stats)  # (D,) per metric
    out = {**report, "metrics": _with_intervals(point, drawn, level)}
    if reference is not None:
        ref_point, ref_drawn = (
            metrics_of_sums(reference.sum(axis=0)),
            metrics_of_sums(counts @ reference),
        )
        out["ratio_to_reference"] = _with_intervals(
            _ratio(point, ref_point), _ratio(drawn, ref_drawn), level
        )
    return out


def _ratio(a: Any, b: Any) -> Any:
    if isinstance(a, dict):
        return {k: _ratio(a[k], b[k]) for k in a}
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(a) / np.asarray(b)
