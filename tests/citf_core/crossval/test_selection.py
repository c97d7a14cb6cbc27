"""``citf cv --selection``: a run's fold models scored with the path of each rule."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

from citf_core.crossval import Recipe, run_cv
from citf_core.crossval.protocol import Stage
from citf_core.crossval.selection import RULES, as_one_mode, rule_modes, selection_report
from citf_core.model.prediction import Prediction
from tests.citf_core.crossval.test_run import _protocol, domains  # noqa: F401 (a fixture)
from tests.citf_core.training.conftest import TINY_CITF


def _prediction() -> tuple[Prediction, SimpleNamespace]:
    """Two targets, 9 modes at constant offsets 0..8 m along y, 3 future steps; target 0's
    future is at y = 2 (mode 2), target 1's at y = 7.4 (mode 7); the most probable modes
    are 4 and 0, the maneuvers that happened modes 5 and 7; within the true lateral
    maneuver (rows 3-5 and 6-8) the most probable are 4 and 6, within the true
    longitudinal (columns 2, 5, 8 and 1, 4, 7) 8 and 1."""
    offsets = torch.arange(9.0)
    mu = torch.zeros(2, 9, 3, 2)
    mu[..., 1] = offsets[None, :, None]
    prob = torch.full((2, 9), 0.05)
    prob[0, 4], prob[1, 0] = 0.6, 0.6
    prob[0, 8], prob[1, 6], prob[1, 1] = 0.1, 0.1, 0.09
    future = torch.zeros(2, 3, 2)
    future[0, :, 1], future[1, :, 1] = 2.0, 7.4
    batch = SimpleNamespace(
        future_xy_m=future,
        future_mask=torch.ones(2, 3, dtype=torch.bool),
        lateral=torch.tensor([1, 2]),
        longitudinal=torch.tensor([2, 1]),
    )
    thirds = torch.full((2, 3), 1 / 3)
    pred = Prediction(
        mu, torch.ones(2, 9, 3, 2), torch.zeros(2, 9, 3), prob / prob.sum(1, keepdim=True),
        thirds, thirds,
    )  # fmt: skip
    return pred, batch


def test_each_rule_picks_its_mode() -> None:
    pred, batch = _prediction()
    weights = rule_modes(pred, batch)  # type: ignore[arg-type]
    assert set(weights) == set(RULES)
    picked = {rule: w.argmax(dim=1).tolist() for rule, w in weights.items()}
    assert picked["most_probable"] == [4, 0]
    assert picked["true_maneuver"] == [5, 7]  # 3 * lateral + longitudinal
    assert picked["nearest"] == [2, 7]
    assert picked["true_lateral"] == [4, 6]
    assert picked["true_longitudinal"] == [8, 1]
    mean = as_one_mode(pred, weights["mixture_mean"]).mu_m[:, 0, 0, 1]
    want = (pred.mode_prob * torch.arange(9.0)).sum(dim=1)
    torch.testing.assert_close(mean, want)
    one = as_one_mode(pred, weights["nearest"])
    assert one.n_modes == 1 and torch.equal(one.mu_m[:, 0], pred.mu_m[[0, 1], [2, 7]])


def test_the_protocols_rule_gives_the_runs_own_numbers(
    domains: dict[str, Path],  # noqa: F811
    tmp_path: Path,
) -> None:
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    protocol = _protocol(domains)
    run = run_cv(protocol, Recipe("tiny", "citf", (Stage(("real",), train),)), tmp_path, [0])
    report = selection_report(protocol, tmp_path, [0])
    for name, d in report["domains"].items():
        own = run["domains"][name]["ratio_to_cv"]
        rule = d["rules"]["most_probable"]
        assert rule["ade_m"]["value"] == pytest.approx(own["ade_m"]["value"], rel=1e-9)
        for h, entry in rule["rmse_m"].items():
            if own["rmse_m"][h]["value"] is not None:
                assert entry["value"] == pytest.approx(own["rmse_m"][h]["value"], rel=1e-9)
        assert d["points_at_horizon"] == run["domains"][name]["points_at_horizon"]
    with pytest.raises(ValueError, match="fold 1 has no result"):
        selection_report(protocol, tmp_path, [1])
