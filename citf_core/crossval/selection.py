"""How much of a run's error is its choice among its modes.

Every fold model of a cross-validation run is scored again on its own held-out windows
with the path each rule picks, against constant velocity on the same windows (the fold's
recorded reference), with the protocol's paired bootstrap over recording groups:

- ``most_probable``: the protocol's rule, so its numbers are the run's own;
- ``true_maneuver``: the mode of the maneuver that happened, what these paths give with
  a perfect maneuver classifier;
- ``true_lateral`` / ``true_longitudinal``: one half of the maneuver that happened, the
  model's most probable mode within it (which half of the choice costs the error);
- ``mixture_mean``: the probability-weighted mean of the modes, the point of least
  expected squared error under the model's own mixture (not one of its paths);
- ``nearest``: the mode of least squared error over the observed future, a bound on
  any choice among these paths.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from citf_core.batch import LONGITUDINAL_MANEUVERS, Batch
from citf_core.crossval.data import load_domain, subset
from citf_core.crossval.fold import EVAL_BATCH, RESULT_FILE, fold_dir, per_recording, run_model
from citf_core.crossval.protocol import Protocol
from citf_core.crossval.report import by_group, load_result
from citf_core.evaluation.accumulate import target_stats
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts
from citf_core.evaluation.metrics import HORIZONS_S
from citf_core.model.inputs import predict, wants_scene
from citf_core.model.prediction import Prediction
from citf_core.reporting.cv_tables import interval_text
from citf_core.sampling.shards import SampleTensors
from citf_core.scene import SceneBatch
from citf_core.training.loss import nearest_mode, true_mode

RULES = (
    "most_probable",
    "true_maneuver",
    "true_lateral",
    "true_longitudinal",
    "mixture_mean",
    "nearest",
)


def rule_modes(pred: Prediction, batch: Batch | SceneBatch) -> dict[str, Tensor]:
    """Per rule (B, M) weights of the modes that make its path: one-hot but for the mean.
    The maneuver's mode and the nearest are the training loss's (``true_mode``,
    ``nearest_mode``)."""
    m, dtype = pred.n_modes, pred.mode_prob.dtype

    def one_hot(index: Tensor) -> Tensor:
        return torch.nn.functional.one_hot(index, m).to(dtype)

    return {
        "most_probable": one_hot(pred.mode_prob.argmax(dim=1)),
        "true_maneuver": one_hot(true_mode(pred, batch)[3]),
        **_half_true(pred, batch, one_hot),
        "mixture_mean": pred.mode_prob,
        "nearest": one_hot(nearest_mode(pred, batch)),
    }


def _half_true(
    pred: Prediction, batch: Batch | SceneBatch, one_hot: Callable[[Tensor], Tensor]
) -> dict[str, Tensor]:
    """The most probable mode within the true lateral (of 3 × 3 modes, a row) and within
    the true longitudinal maneuver (a column); for a one-mode model its one mode."""
    if pred.n_modes == 1:
        zeros = torch.zeros_like(pred.mode_prob[:, 0], dtype=torch.long)
        return {"true_lateral": one_hot(zeros), "true_longitudinal": one_hot(zeros)}
    assert batch.lateral is not None and batch.longitudinal is not None
    n_lon = len(LONGITUDINAL_MANEUVERS)
    grid = pred.mode_prob.reshape(-1, pred.n_modes // n_lon, n_lon)  # (B, lateral, longitudinal)
    rows = torch.arange(grid.shape[0])
    lon_given_lat = grid[rows, batch.lateral].argmax(dim=1)
    lat_given_lon = grid[rows, :, batch.longitudinal].argmax(dim=1)
    return {
        "true_lateral": one_hot(batch.lateral * n_lon + lon_given_lat),
        "true_longitudinal": one_hot(lat_given_lon * n_lon + batch.longitudinal),
    }


def as_one_mode(pred: Prediction, weights: Tensor) -> Prediction:
    """The one-mode prediction whose mean is the ``weights`` (B, M) mix of the modes' means;
    its uncertainty is the most probable mode's (the rules judge the path only)."""
    rows = torch.arange(weights.shape[0])
    top = pred.mode_prob.argmax(dim=1)
    mu = (weights[:, :, None, None] * pred.mu_m).sum(dim=1, keepdim=True)
    ones = torch.ones_like(pred.mode_prob[:, :1])
    return Prediction(
        mu,
        pred.sigma_m[rows, top][:, None],
        pred.rho[rows, top][:, None],
        ones,
        pred.lateral_prob,
        pred.longitudinal_prob,
    )


def _fold_stats(model: torch.nn.Module, test: SampleTensors) -> dict[str, np.ndarray]:
    """Per rule (W, S) statistics of ``model`` on the windows ``test``."""
    from citf_core.model.registry import model_config

    dt_s = float(model_config(model).dt_s)
    scene = wants_scene(model)
    rows: dict[str, list[np.ndarray]] = {r: [] for r in RULES}
    model.eval()
    for i in range(0, len(test), EVAL_BATCH):
        batch = test.batch_for(slice(i, i + EVAL_BATCH), scene)
        with torch.no_grad():
            pred = predict(model, batch)
        assert batch.future_xy_m is not None and batch.future_mask is not None
        assert batch.lateral is not None and batch.longitudinal is not None
        for rule, weights in rule_modes(pred, batch).items():
            one = as_one_mode(pred, weights)
            future, lateral, longitudinal = batch.future_xy_m, batch.lateral, batch.longitudinal
            stats = target_stats(one, future, batch.future_mask, lateral, longitudinal, dt_s)
            rows[rule].append(stats)
    return {rule: np.concatenate(parts) for rule, parts in rows.items()}


def selection_report(
    protocol: Protocol, run: Path, folds: list[int] | None = None
) -> dict[str, Any]:
    """Per domain and rule: RMSE per horizon and ADE over CV on the same windows, with
    paired intervals, over ``folds`` of ``run`` (None: all; each must have a result)."""
    folds = list(range(protocol.folds)) if folds is None else sorted(folds)
    for f in folds:
        if not 0 <= f < protocol.folds:
            raise ValueError(f"fold {f} is not one of the protocol's {protocol.folds} folds")
        if not (fold_dir(run, f) / RESULT_FILE).is_file():
            raise ValueError(f"{run}: fold {f} has no result; score it first")
    data = [load_domain(d, protocol.folds) for d in protocol.domains]
    names: dict[str, list[np.ndarray]] = {d.name: [] for d in data}
    sums: dict[str, dict[str, list[np.ndarray]]] = {d.name: {r: [] for r in RULES} for d in data}
    reference: dict[str, list[np.ndarray]] = {d.name: [] for d in data}
    for f in folds:
        model = run_model(run, f)
        recorded = load_result(fold_dir(run, f) / RESULT_FILE)
        for d in data:
            test = subset(d.samples, d.windows([f]))
            recordings = np.unique(test.recording)
            if not np.array_equal(recordings, recorded[f"{d.name}/recordings"]):
                raise ValueError(f"{run}: fold {f} scored other {d.name} recordings")
            for rule, stats in _fold_stats(model, test).items():
                sums[d.name][rule].append(per_recording(stats, test.recording)[1])
            names[d.name].append(recordings)
            reference[d.name].append(recorded[f"{d.name}/reference"])
    domains: dict[str, Any] = {}
    for spec in protocol.domains:
        all_names = np.concatenate(names[spec.name])
        groups, ref = by_group(all_names, np.concatenate(reference[spec.name]), spec.group_regex)
        counts = draw_counts(len(groups), protocol.draws, protocol.seed)
        rules, points = {}, {}
        for rule in RULES:
            _, stats = by_group(all_names, np.concatenate(sums[spec.name][rule]), spec.group_regex)
            report = bootstrap_report(stats, counts, protocol.level, reference=ref)
            ratio = report["ratio_to_reference"]
            rules[rule] = {"rmse_m": ratio["rmse_m"], "ade_m": ratio["ade_m"]}
            points = report["points_at_horizon"]  # the same windows for every rule
        domains[spec.name] = {"groups": len(groups), "points_at_horizon": points, "rules": rules}
    return {"run": str(run), "folds": folds, "level": protocol.level, "domains": domains}


def markdown_selection(report: dict[str, Any]) -> str:
    """The report as one table per domain: each rule's RMSE at 1-5 s and ADE over CV."""
    lines = [
        f"{report['run']}: the path each rule picks, over CV on the same windows (folds "
        f"{report['folds']}, {round(100 * report['level'])}% paired intervals)"
    ]
    for name, d in report["domains"].items():
        points = " / ".join(str(d["points_at_horizon"][str(h)]) for h in HORIZONS_S)
        lines += [
            "",
            f"{name}: {d['groups']} groups, points {points}",
            "",
            "| rule | RMSE 1-5 s / CV | ADE / CV |",
            "|---|---|---|",
        ]
        for rule, r in d["rules"].items():
            rmse = " / ".join(interval_text(r["rmse_m"][str(h)], 3) for h in HORIZONS_S)
            lines.append(f"| {rule} | {rmse} | {interval_text(r['ade_m'], 3)} |")
    return "\n".join(lines)
