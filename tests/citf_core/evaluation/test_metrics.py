"""Metrics against hand-computed values, and the cv baseline on constant velocity."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from citf_core.evaluation import MetricSums
from citf_core.evaluation.accumulate import STAT_COLUMNS, aligned_stats, metrics_of_sums
from citf_core.evaluation.metrics import (
    ade_fde,
    brier_min_fde_m,
    inside_ellipses,
    min_fde_mode,
    missed,
)
from citf_core.model.prediction import Prediction


def _prediction(mu: torch.Tensor, probs: list[float]) -> Prediction:
    b, m, f, _ = mu.shape
    lat = torch.tensor([[1.0, 0.0, 0.0]]).repeat(b, 1)
    lon = torch.tensor([[0.0, 1.0, 0.0]]).repeat(b, 1)
    return Prediction(
        mu, torch.ones(b, m, f, 2), torch.zeros(b, m, f), torch.tensor([probs] * b), lat, lon
    )


def test_hand_computed_metrics_use_the_most_probable_mode_and_observed_points() -> None:
    f = 25
    truth = torch.zeros(1, f, 2)
    mu = torch.zeros(1, 2, f, 2)
    mu[0, 0, :, 0] = 3.0  # most probable mode: 3 m off everywhere
    mu[0, 1, :, 0] = 1.0  # better mode, lower probability
    mask = torch.ones(1, f, dtype=torch.bool)
    mask[0, 20:] = False  # observed until 4 s
    sums = MetricSums()
    sums.add(_prediction(mu, [0.7, 0.3]), truth, mask, torch.tensor([0]), torch.tensor([2]))
    r = sums.result()
    assert r["rmse_m"]["1"] == pytest.approx(3.0) and r["rmse_m"]["4"] == pytest.approx(3.0)
    assert math.isnan(r["rmse_m"]["5"])  # nobody observed at 5 s
    assert r["ade_m"] == pytest.approx(3.0) and r["fde_m"] == pytest.approx(3.0)
    assert r["min_ade_m"] == pytest.approx(1.0) and r["min_fde_m"] == pytest.approx(1.0)
    assert r["maneuver_accuracy"] == {"lateral": 1.0, "longitudinal": 0.0}
    # NLL per point of the mixture of two unit Gaussians at x = 3 and x = 1, 20 points.
    nll_point = math.log(2 * math.pi)
    per_mode = [20 * (nll_point + 0.5 * 9), 20 * (nll_point + 0.5 * 1)]
    mix = -math.log(0.7 * math.exp(-per_mode[0]) + 0.3 * math.exp(-per_mode[1]))
    assert r["nll"] == pytest.approx(mix / 20, rel=1e-5)
    assert r["samples"] == 1


def test_rmse_pools_squared_errors_over_targets() -> None:
    mu = torch.zeros(2, 1, 25, 2)
    mu[0, 0, :, 1] = 1.0
    mu[1, 0, :, 1] = 3.0
    sums = MetricSums()
    sums.add(
        _prediction(mu, [1.0]),
        torch.zeros(2, 25, 2),
        torch.ones(2, 25, dtype=torch.bool),
        torch.zeros(2, dtype=torch.long),
        torch.zeros(2, dtype=torch.long),
    )
    assert sums.result()["rmse_m"]["3"] == pytest.approx(math.sqrt((1 + 9) / 2))
    assert sums.result()["ade_m"] == pytest.approx(2.0)


def test_fde_is_at_the_last_observed_point() -> None:
    err = torch.arange(25, dtype=torch.float32)[None]
    mask = torch.zeros(1, 25, dtype=torch.bool)
    mask[0, :7] = True
    ade, fde = ade_fde(err, mask)
    assert fde.item() == 6.0 and ade.item() == pytest.approx(3.0)


def test_targets_without_future_are_skipped() -> None:
    sums = MetricSums()
    sums.add(
        _prediction(torch.zeros(1, 1, 25, 2), [1.0]),
        torch.zeros(1, 25, 2),
        torch.zeros(1, 25, dtype=torch.bool),
        torch.zeros(1, dtype=torch.long),
        torch.zeros(1, dtype=torch.long),
    )
    assert sums.result()["samples"] == 0


def test_miss_and_brier_min_fde_by_hand() -> None:
    f = 25
    truth = torch.zeros(2, f, 2)
    mu = torch.zeros(2, 2, f, 2)
    mu[0, 0, -1, 0], mu[0, 1, -1, 0] = 1.5, 4.0  # target 0: mode 0 ends 1.5 m off (a hit)
    mu[1, 0, -1, 0], mu[1, 1, -1, 0] = 5.0, 3.0  # target 1: best ends 3 m off (a miss)
    pred = _prediction(mu, [0.8, 0.2])
    mask = torch.ones(2, f, dtype=torch.bool)
    min_fde, best = min_fde_mode(pred, truth, mask)
    assert min_fde.tolist() == [1.5, 3.0] and best.tolist() == [0, 1]
    assert missed(min_fde).tolist() == [0.0, 1.0]
    assert missed(min_fde, threshold_m=1.0).tolist() == [1.0, 1.0]
    brier = brier_min_fde_m(min_fde, torch.tensor([0.8, 0.2]))
    assert brier.tolist() == pytest.approx([1.5 + 0.2**2, 3.0 + 0.8**2])
    sums = MetricSums()
    sums.add(pred, truth, mask, torch.tensor([0, 1]), torch.tensor([1, 1]))
    r = sums.result()
    assert r["miss_rate_2m"] == pytest.approx(0.5)
    assert r["brier_min_fde_m"] == pytest.approx((1.54 + 3.64) / 2)
    # both targets: lateral sure of keep (1.0), right once; longitudinal sure, right twice
    assert r["maneuver_ece"]["lateral"] == pytest.approx(0.5)
    assert r["maneuver_ece"]["longitudinal"] == pytest.approx(0.0)
    # the joint mode: 0.8 sure of mode 0 twice, the true modes 1 and 4: wrong twice
    assert r["maneuver_ece"]["mode"] == pytest.approx(0.8)
    (top,) = r["mode_reliability"]  # one bin holds both targets; empty bins are left out
    assert top["confidence"] == pytest.approx(0.8) and top["upper"] in (0.8, 0.9)
    assert top["accuracy"] == 0.0 and top["share"] == 1.0


def test_points_inside_the_sigma_ellipses_by_hand() -> None:
    f = 25
    mu = torch.zeros(1, 1, f, 2)
    pred = _prediction(mu, [1.0])  # unit sigmas, no correlation (see _prediction)
    truth = torch.zeros(1, f, 2)
    truth[0, :10, 0] = 0.5  # inside 1 sigma
    truth[0, 10:20, 1] = 1.5  # inside 2 sigma only
    truth[0, 20:, 0] = 3.0  # outside both
    mask = torch.ones(1, f, dtype=torch.bool)
    mask[0, -1] = False  # an unobserved point never counts
    assert inside_ellipses(pred, truth, mask).tolist() == [[10, 20]]
    sums = MetricSums()
    sums.add(pred, truth, mask, torch.zeros(1, dtype=torch.long), torch.zeros(1, dtype=torch.long))
    assert sums.result()["inside_sigma"] == pytest.approx({"1": 10 / 24, "2": 20 / 24})


def test_statistics_of_an_older_version_read_null_for_the_new_metrics() -> None:
    old_columns = [c for c in STAT_COLUMNS if not c.startswith(("missed", "brier", "lateral_bin",
                   "longitudinal_bin", "mode_bin", "inside_", "future_points"))]  # fmt: skip
    full = np.arange(len(STAT_COLUMNS), dtype=np.float64) + 1.0
    old = full[[STAT_COLUMNS.index(c) for c in old_columns]]
    aligned = aligned_stats(old[None], old_columns)[0]
    now, then = metrics_of_sums(full), metrics_of_sums(aligned)
    assert then["ade_m"] == now["ade_m"] and then["rmse_m"] == now["rmse_m"]
    assert np.isnan(then["miss_rate_2m"]) and np.isnan(then["maneuver_ece"]["lateral"])
    assert np.isnan(then["inside_sigma"]["1"]) and np.isnan(then["maneuver_ece"]["mode"])
    with pytest.raises(ValueError, match="not this version"):
        aligned_stats(old[None], [*old_columns[:-1], "a_column_from_elsewhere"])
