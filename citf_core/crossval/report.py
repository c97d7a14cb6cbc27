"""The cross-validated report: fold results pooled per domain, bootstrap intervals over
recording groups, ratios to constant velocity on the same windows, per-fold points, costs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from citf_core.crossval.fold import COST_FILE, RESULT_FILE, fold_dir
from citf_core.crossval.protocol import Protocol, Recipe
from citf_core.evaluation.accumulate import aligned_stats, reliability, report_of_sums
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts
from citf_core.evaluation.folds import natural_key, recording_group
from citf_core.reporting.cv_tables import interval_text

RATIO_KEYS = ("rmse_m", "ade_m", "fde_m", "min_ade_m", "min_fde_m")
_NONE: dict[str, Any] = {"value": None, "ci": [None, None]}


def by_group(
    names: np.ndarray, stats: np.ndarray, group_regex: str
) -> tuple[list[str], np.ndarray]:
    """(groups, summed statistics (G, S)) of per-recording ``stats`` (R, S): the bootstrap
    draws groups, since the sub-scenes of one scene number are copies of the same traffic
    (docs/data.md: US-101's ``10_1`` and ``10_3`` are identical)."""
    groups = [recording_group(str(n), group_regex) for n in names]
    ordered = sorted(set(groups), key=natural_key)
    index = np.array([ordered.index(g) for g in groups])
    sums = np.zeros((len(ordered), stats.shape[1]))
    np.add.at(sums, index, stats)
    return ordered, sums


def _domain_report(protocol: Protocol, results: list[Any], domain: str) -> dict[str, Any]:
    names = np.concatenate([r[f"{domain}/recordings"] for r in results])
    if len(set(names.tolist())) != names.size:
        raise ValueError(f"domain {domain}: a recording was scored in two folds")
    if not names.size:
        raise ValueError(f"domain {domain}: no recording was scored")
    regex = next(d.group_regex for d in protocol.domains if d.name == domain)
    groups, model = by_group(names, np.concatenate([r[f"{domain}/model"] for r in results]), regex)
    _, reference = by_group(
        names, np.concatenate([r[f"{domain}/reference"] for r in results]), regex
    )
    counts = draw_counts(len(groups), protocol.draws, protocol.seed)
    full = bootstrap_report(model, counts, protocol.level, reference=reference)
    ratio = {k: v for k, v in full.pop("ratio_to_reference").items() if k in RATIO_KEYS}
    cv_report = report_of_sums(reference.sum(axis=0))
    return {
        "recordings": int(names.size),
        "groups": len(groups),
        "windows": full.pop("samples"),
        "points_at_horizon": full.pop("points_at_horizon"),
        "metrics": full["metrics"],
        "mode_reliability": reliability(model.sum(axis=0), "mode"),
        "ratio_to_cv": ratio,
        "cv_on_same_windows": {k: cv_report[k] for k in ("rmse_m", "ade_m", "fde_m")},
    }


def _per_fold(results: list[Any], folds: list[int], domain: str) -> list[dict[str, Any]]:
    rows = []
    for fold, r in zip(folds, results, strict=True):
        rep = report_of_sums(r[f"{domain}/model"].sum(axis=0))
        rows.append(
            {
                "fold": fold,
                "windows": rep["samples"],
                "rmse_m": rep["rmse_m"],
                "ade_m": rep["ade_m"],
                "fde_m": rep["fde_m"],
            }
        )
    return rows


def load_result(path: Path) -> dict[str, np.ndarray]:
    """A fold's result file with its statistics in this version's columns (a metric added
    since the file was written reads null; see ``aligned_stats``)."""
    with np.load(path) as z:
        columns = z["columns"].tolist()
        try:
            return {
                k: aligned_stats(z[k], columns) if k.endswith(("/model", "/reference")) else z[k]
                for k in z.files
            }
        except ValueError as exc:
            raise ValueError(
                f"{path.parent}: {exc}; written by another version, remove it"
            ) from exc


def cv_report(
    protocol: Protocol,
    recipe: Recipe,
    out_dir: Path,
    folds: list[int],
    groups: dict[str, dict[int, list[str]]],
    wall_s: float,
) -> dict[str, Any]:
    """The JSON report of the folds ``folds`` (all k unless screening) under ``out_dir``."""
    results = [load_result(fold_dir(out_dir, f) / RESULT_FILE) for f in folds]
    costs = [json.loads((fold_dir(out_dir, f) / COST_FILE).read_text()) for f in folds]
    domains = [d.name for d in protocol.domains]
    return {
        "recipe": recipe.to_dict(),
        "protocol": protocol.to_dict(),
        "folds_scored": folds,
        "complete": len(folds) == protocol.folds,
        "fold_groups": {d: {str(i): g for i, g in groups[d].items()} for d in domains},
        "domains": {
            d: {**_domain_report(protocol, results, d), "per_fold": _per_fold(results, folds, d)}
            for d in domains
        },
        "cost": {"wall_s": round(wall_s, 1), "folds": costs},
    }


def markdown_summary(report: dict[str, Any]) -> str:
    """Per domain one row: RMSE per horizon with its interval, ADE, FDE, ratios to CV."""
    lines = []
    for name, d in report["domains"].items():
        m, r = d["metrics"], d["ratio_to_cv"]
        ece = m.get("maneuver_ece", {})  # absent from reports written before these metrics
        inside = m.get("inside_sigma", {})
        rmse = " / ".join(interval_text(m["rmse_m"][h]) for h in m["rmse_m"])
        points = " / ".join(str(p) for p in d["points_at_horizon"].values())
        lines.append(
            f"{name}: {d['recordings']} recordings, {d['windows']} windows, points {points}\n"
            f"  RMSE 1-5 s {rmse} m\n"
            f"  ADE {interval_text(m['ade_m'])} m, FDE {interval_text(m['fde_m'])} m, "
            f"minADE {interval_text(m['min_ade_m'])} m\n"
            f"  MR 2 m {interval_text(m.get('miss_rate_2m', _NONE), 3)}, "
            f"brier-minFDE {interval_text(m.get('brier_min_fde_m', _NONE))} m, "
            f"ECE lat / lon {interval_text(ece.get('lateral', _NONE), 3)} / "
            f"{interval_text(ece.get('longitudinal', _NONE), 3)}, "
            f"mode ECE {interval_text(ece.get('mode', _NONE), 3)}, inside 1 / 2 sigma "
            f"{interval_text(inside.get('1', _NONE), 3)} / "
            f"{interval_text(inside.get('2', _NONE), 3)}\n"
            f"  / CV: RMSE 5 s {interval_text(r['rmse_m']['5'], 3)}, "
            f"ADE {interval_text(r['ade_m'], 3)}"
        )
    return "\n".join(lines)
