"""Expected calibration error from per-bin sums, over tiny hand-made probabilities."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from citf_core.evaluation.calibration import confidence_bins, expected_calibration_error


def test_each_target_lands_in_the_bin_of_its_top_probability() -> None:
    prob = torch.tensor([[0.1, 0.85, 0.05], [0.5, 0.25, 0.25], [1.0, 0.0, 0.0], [0.35, 0.35, 0.3]])
    label = torch.tensor([1, 2, 0, 0])
    bins = confidence_bins(prob, label, n_bins=10)
    assert bins.shape == (4, 10, 3)
    # (0.8, 0.9] holds 0.85, (0.4, 0.5] 0.5, (0.9, 1] 1.0, (0.3, 0.4] 0.35 (ties: the first)
    assert [int(b[:, 0].argmax()) for b in bins] == [8, 4, 9, 3]
    np.testing.assert_allclose(bins.sum(dim=1), [[1, 0.85, 1], [1, 0.5, 0], [1, 1.0, 1],
                                                 [1, 0.35, 1]], atol=1e-6)  # fmt: skip


@pytest.mark.parametrize(
    ("prob", "label", "ece"),
    [
        # two at 0.5, one right: calibrated
        ([[0.5, 0.5, 0.0], [0.5, 0.0, 0.5]], [0, 1], 0.0),
        # always sure, right once in two: |0.5 - 1.0|
        ([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [0, 2], 0.5),
        # 0.9 right, 0.6 wrong (different bins): (0.1 + 0.6) / 2
        ([[0.9, 0.1, 0.0], [0.0, 0.6, 0.4]], [0, 2], 0.35),
        # uniform thirds (a physics baseline) right once in three: |1/3 - 1/3|
        ([[1 / 3] * 3] * 3, [0, 1, 2], 0.0),
    ],
)
def test_ece_of_hand_made_probabilities(prob: list, label: list, ece: float) -> None:
    bins = confidence_bins(torch.tensor(prob, dtype=torch.float64), torch.tensor(label))
    assert expected_calibration_error(bins.sum(dim=0).numpy()) == pytest.approx(ece, abs=1e-9)


def test_ece_pools_summed_bins_and_is_nan_without_targets() -> None:
    a = confidence_bins(torch.tensor([[1.0, 0.0, 0.0]]), torch.tensor([0])).numpy()
    b = confidence_bins(torch.tensor([[1.0, 0.0, 0.0]]), torch.tensor([1])).numpy()
    both = np.stack([a[0], b[0], a[0] + b[0]])  # leading axis: three pools at once
    np.testing.assert_allclose(expected_calibration_error(both), [0.0, 1.0, 0.5])
    assert np.isnan(expected_calibration_error(np.zeros((10, 3))))
