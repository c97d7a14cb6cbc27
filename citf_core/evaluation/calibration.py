"""Calibration of predicted class probabilities: expected calibration error (ECE) over
equal-width confidence bins, kept as per-bin sums so that it pools and bootstraps like the
other metrics (:mod:`citf_core.evaluation.accumulate`).

Shapes: B targets, C classes, K bins.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

N_BINS = 10
# Per bin: targets, summed confidence, summed correctness.
BIN_FIELDS = ("n", "confidence", "correct")


def confidence_bins(prob: Tensor, label: Tensor, n_bins: int = N_BINS) -> Tensor:
    """(B, K, 3) float64: each target's [1, confidence, correct] in the bin of its top
    probability (bins (0, 1/K], ..., ((K-1)/K, 1]), zeros in the others. prob (B, C)
    rows of probabilities, label (B,) the true class."""
    conf, predicted = prob.max(dim=1)
    index = (conf.double() * n_bins).ceil().long().clamp(1, n_bins) - 1
    row = torch.stack(
        [torch.ones_like(conf, dtype=torch.float64), conf.double(), (predicted == label).double()],
        dim=1,
    )  # (B, 3)
    out = torch.zeros(prob.shape[0], n_bins, 3, dtype=torch.float64)
    out[torch.arange(prob.shape[0]), index] = row
    return out


def expected_calibration_error(bins: np.ndarray) -> np.ndarray:
    """ECE of summed bins (..., K, 3): sum over bins of n_k / N * |accuracy_k -
    confidence_k|, i.e. sum_k |correct_k - confidence_k| / N. NaN with no target."""
    b = np.asarray(bins, dtype=np.float64)
    n = b[..., 0].sum(axis=-1)
    gap = np.abs(b[..., 2] - b[..., 1]).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, gap / n, np.nan)
