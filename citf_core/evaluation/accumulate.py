"""Per-target metric statistics, their sums over batches, and the final report dict.

Every reported metric is a ratio of two sums over targets (RMSE at a horizon: squared
errors over observed points; ADE: per-target ADE over targets). Keeping the per-target
terms (:func:`target_stats`) lets one code path give the plain report (sum over all
targets) and the cross-validated one (sums per recording, resampled by the bootstrap).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor

from citf_core.evaluation.calibration import (
    BIN_FIELDS,
    N_BINS,
    confidence_bins,
    expected_calibration_error,
)
from citf_core.evaluation.metrics import (
    HORIZONS_S,
    ade_fde,
    brier_min_fde_m,
    displacement_m,
    inside_ellipses,
    min_fde_mode,
    min_over_modes,
    missed,
    mixture_nll_per_point,
)
from citf_core.model.prediction import Prediction

MISS_THRESHOLD_M = 2.0
# The maneuver heads, and "mode": the joint lateral x longitudinal maneuver of the most
# probable mode (its confidence is the mode's probability: the reliability diagram).
MANEUVER_HEADS = ("lateral", "longitudinal", "mode")
SIGMA_RADII = (1, 2)
# Columns of a statistics row: per horizon the squared error and whether the point was
# observed, then per-target terms (with the maneuver heads' calibration bins) and, last,
# the target count.
STAT_COLUMNS = (
    *(f"sq_err_{h}s" for h in HORIZONS_S),
    *(f"seen_{h}s" for h in HORIZONS_S),
    "ade_m",
    "fde_m",
    "min_ade_m",
    "min_fde_m",
    "nll",
    "lateral_correct",
    "longitudinal_correct",
    "missed_2m",
    "brier_min_fde_m",
    "future_points",
    *(f"inside_{k}sigma" for k in SIGMA_RADII),
    *(f"{head}_bin{k}_{f}" for head in MANEUVER_HEADS for k in range(N_BINS) for f in BIN_FIELDS),
    "targets",
)
_COL = {name: i for i, name in enumerate(STAT_COLUMNS)}
_BINS = {head: _COL[f"{head}_bin0_n"] for head in MANEUVER_HEADS}  # first column of each


def target_stats(
    pred: Prediction,
    future_xy_m: Tensor,
    future_mask: Tensor,
    lateral: Tensor,
    longitudinal: Tensor,
    dt_s: float = 0.2,
) -> np.ndarray:
    """(B, len(STAT_COLUMNS)) float64 statistics per target; all zeros for a target with
    no observed future point (it then counts nowhere)."""
    keep = future_mask.any(dim=1)
    err = displacement_m(pred.most_likely_xy_m(), future_xy_m)  # (B, F)
    out = torch.zeros(err.shape[0], len(STAT_COLUMNS), dtype=torch.float64)
    for h in HORIZONS_S:
        step = round(h / dt_s) - 1
        if step < future_mask.shape[1]:
            seen = future_mask[:, step]
            out[:, _COL[f"sq_err_{h}s"]] = torch.where(seen, err[:, step].double() ** 2, 0.0)
            out[:, _COL[f"seen_{h}s"]] = seen.double()
    ade, fde = ade_fde(err, future_mask)
    min_ade, min_fde = min_over_modes(pred, future_xy_m, future_mask)
    out[:, _COL["ade_m"]] = ade.double()
    out[:, _COL["fde_m"]] = fde.double()
    out[:, _COL["min_ade_m"]] = min_ade.double()
    out[:, _COL["min_fde_m"]] = min_fde.double()
    out[:, _COL["nll"]] = mixture_nll_per_point(pred, future_xy_m, future_mask).double()
    out[:, _COL["lateral_correct"]] = (pred.lateral_prob.argmax(1) == lateral).double()
    out[:, _COL["longitudinal_correct"]] = (
        pred.longitudinal_prob.argmax(1) == longitudinal
    ).double()
    out[:, _COL["targets"]] = 1.0
    min_fde, best = min_fde_mode(pred, future_xy_m, future_mask)
    best_prob = pred.mode_prob.gather(1, best[:, None])[:, 0]
    out[:, _COL["missed_2m"]] = missed(min_fde.double(), MISS_THRESHOLD_M)
    out[:, _COL["brier_min_fde_m"]] = brier_min_fde_m(min_fde.double(), best_prob.double())
    out[:, _COL["future_points"]] = future_mask.sum(dim=1).double()
    inside = inside_ellipses(pred, future_xy_m, future_mask, tuple(map(float, SIGMA_RADII)))
    for i, k in enumerate(SIGMA_RADII):
        out[:, _COL[f"inside_{k}sigma"]] = inside[:, i].double()
    mode_label = lateral * pred.longitudinal_prob.shape[1] + longitudinal
    labels = {"lateral": lateral, "longitudinal": longitudinal, "mode": mode_label}
    for head, label in labels.items():
        bins = confidence_bins(getattr(pred, f"{head}_prob"), label)  # (B, K, 3)
        out[:, _BINS[head] : _BINS[head] + N_BINS * len(BIN_FIELDS)] = bins.reshape(len(bins), -1)
    out[~keep] = 0.0
    return out.numpy()


def metrics_of_sums(sums: np.ndarray) -> dict[str, Any]:
    """Metric arrays of summed statistics (..., len(STAT_COLUMNS)): each value has the
    leading shape of ``sums`` (a scalar for one row); NaN where nothing was observed."""
    s = np.asarray(sums, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = s[..., _COL["targets"]]

        def per_target(name: str) -> np.ndarray:
            return np.where(n > 0, s[..., _COL[name]] / n, np.nan)

        rmse = {}
        for h in HORIZONS_S:
            seen = s[..., _COL[f"seen_{h}s"]]
            rmse[str(h)] = np.where(seen > 0, np.sqrt(s[..., _COL[f"sq_err_{h}s"]] / seen), np.nan)
        return {
            "rmse_m": rmse,
            "ade_m": per_target("ade_m"),
            "fde_m": per_target("fde_m"),
            "min_ade_m": per_target("min_ade_m"),
            "min_fde_m": per_target("min_fde_m"),
            "nll": per_target("nll"),
            "maneuver_accuracy": {
                "lateral": per_target("lateral_correct"),
                "longitudinal": per_target("longitudinal_correct"),
            },
            "miss_rate_2m": per_target("missed_2m"),
            "brier_min_fde_m": per_target("brier_min_fde_m"),
            "maneuver_ece": {head: _ece(s, head) for head in MANEUVER_HEADS},
            "inside_sigma": {
                f"{k}": np.where(
                    s[..., _COL["future_points"]] > 0,
                    s[..., _COL[f"inside_{k}sigma"]] / s[..., _COL["future_points"]],
                    np.nan,
                )
                for k in SIGMA_RADII
            },
        }


def _ece(sums: np.ndarray, head: str) -> np.ndarray:
    """ECE of one maneuver head from summed statistics (..., len(STAT_COLUMNS))."""
    start = _BINS[head]
    bins = sums[..., start : start + N_BINS * len(BIN_FIELDS)]
    return expected_calibration_error(bins.reshape(*bins.shape[:-1], N_BINS, len(BIN_FIELDS)))


def reliability(sums: np.ndarray, head: str = "mode") -> list[dict[str, float]]:
    """The reliability diagram of one head from one summed statistics row: per non-empty
    confidence bin its upper edge, mean confidence, accuracy and share of the targets."""
    start = _BINS[head]
    b = np.asarray(sums[start : start + N_BINS * len(BIN_FIELDS)], dtype=np.float64)
    b = b.reshape(N_BINS, len(BIN_FIELDS))
    total = float(b[:, 0].sum())
    return [
        {
            "upper": (k + 1) / N_BINS,
            "confidence": float(b[k, 1] / b[k, 0]),
            "accuracy": float(b[k, 2] / b[k, 0]),
            "share": float(b[k, 0] / total),
        }
        for k in range(N_BINS)
        if b[k, 0] > 0 and np.isfinite(b[k, 0])
    ]


def aligned_stats(stats: np.ndarray, columns: list[str]) -> np.ndarray:
    """Statistics (..., len(columns)) written with ``columns`` (a fold result of ``citf cv``)
    as (..., len(STAT_COLUMNS)): a column the file lacks (a metric added since) is NaN, so
    its metric reads null and the others are unchanged; an unknown column is refused."""
    unknown = [c for c in columns if c not in _COL]
    if unknown:
        raise ValueError(f"statistics columns {unknown[:3]} are not this version's")
    out = np.full((*stats.shape[:-1], len(STAT_COLUMNS)), np.nan)
    out[..., [_COL[c] for c in columns]] = stats
    return out


def report_of_sums(sums: np.ndarray) -> dict[str, Any]:
    """The metric dict of ``citf evaluate`` from one summed statistics row."""
    sums = np.asarray(sums, dtype=np.float64)
    metrics = _to_float(metrics_of_sums(sums))
    if not sums[_COL["targets"]]:  # no target: ratios over zero targets report 0
        for key in ("ade_m", "fde_m", "min_ade_m", "min_fde_m", "nll"):
            metrics[key] = 0.0
        for key in ("miss_rate_2m", "brier_min_fde_m"):
            metrics[key] = 0.0
        metrics["maneuver_accuracy"] = {"lateral": 0.0, "longitudinal": 0.0}
        metrics["maneuver_ece"] = {head: 0.0 for head in MANEUVER_HEADS}
    return {
        **metrics,
        "mode_reliability": reliability(sums, "mode"),
        "samples": int(sums[_COL["targets"]]),
        "points_at_horizon": {str(h): int(sums[_COL[f"seen_{h}s"]]) for h in HORIZONS_S},
    }


def _to_float(tree: Any) -> Any:
    if isinstance(tree, dict):
        return {k: _to_float(v) for k, v in tree.items()}
    return float(tree)


class MetricSums:
    """Sums of :func:`target_stats` over all targets seen so far; ``result()`` gives the
    JSON metrics."""

    def __init__(self, dt_s: float = 0.2) -> None:
        self.dt_s = dt_s
        self.sums = np.zeros(len(STAT_COLUMNS), dtype=np.float64)

    @property
    def samples(self) -> int:
        return int(self.sums[_COL["targets"]])

    def add(
        self,
        pred: Prediction,
        future_xy_m: Tensor,
        future_mask: Tensor,
        lateral: Tensor,
        longitudinal: Tensor,
    ) -> None:
        """Accumulate one batch; targets without any observed future point are skipped."""
        stats = target_stats(pred, future_xy_m, future_mask, lateral, longitudinal, self.dt_s)
        self.sums += stats.sum(axis=0)

    def result(self) -> dict[str, Any]:
        """The metric dict of ``citf evaluate`` (NaN where nothing was observed)."""
        return report_of_sums(self.sums)


def evaluate_batches(model: torch.nn.Module, batches: Any, dt_s: float = 0.2) -> dict[str, Any]:
    """Metrics of ``model`` (eager or scripted) over an iterable of Batch."""
    return report_of_sums(batch_target_stats(model, batches, dt_s).sum(axis=0))


@torch.no_grad()
def batch_target_stats(model: torch.nn.Module, batches: Any, dt_s: float = 0.2) -> np.ndarray:
    """(targets, len(STAT_COLUMNS)) statistics of ``model`` over an iterable of Batch, in
    the batches' order (rows of targets without a future are zeros)."""
    from citf_core.model.inputs import predict

    model.eval()
    rows = [
        target_stats(
            predict(model, b), b.future_xy_m, b.future_mask, b.lateral, b.longitudinal, dt_s
        )
        for b in batches
    ]
    return np.concatenate(rows) if rows else np.zeros((0, len(STAT_COLUMNS)))
