"""Two cross-validated runs compared on the same windows: a paired bootstrap ratio.

Both runs must have scored the same recordings: all folds of the protocol, or the same
subset of them for screening (``folds``). Per domain,
each draw takes recording groups with replacement and divides run A's metric by run B's
on the drawn groups, so the interval measures the difference between the models, not the
spread of the scenes they share.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from citf_core.crossval.fold import RESULT_FILE, fold_dir
from citf_core.crossval.protocol import Protocol
from citf_core.crossval.report import RATIO_KEYS, by_group, load_result
from citf_core.evaluation.accumulate import STAT_COLUMNS
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts
from citf_core.reporting.cv_tables import interval_text


def _scored(
    run: Path, protocol: Protocol, domain: str, folds: list[int] | None
) -> tuple[np.ndarray, np.ndarray]:
    """(recording names, per-recording model statistics) of the ``folds`` of ``run``
    (None: every fold of the protocol)."""
    results = []
    for f in range(protocol.folds) if folds is None else folds:
        if not 0 <= f < protocol.folds:
            raise ValueError(f"fold {f} is not one of the protocol's {protocol.folds} folds")
        path = fold_dir(run, f) / RESULT_FILE
        if not path.is_file():
            raise ValueError(f"{run}: fold {f} has no result; compare scored folds only")
        results.append(load_result(path))
    names = np.concatenate([r[f"{domain}/recordings"] for r in results])
    return names, np.concatenate([r[f"{domain}/model"] for r in results])


def compare_runs(
    protocol: Protocol, run_a: Path, run_b: Path, folds: list[int] | None = None
) -> dict[str, Any]:
    """Per domain: A's ratio to B for RMSE per horizon, ADE, FDE, minADE and minFDE, with
    paired intervals, and both runs' points at each horizon (equal by construction), on
    ``folds`` (None: all; a subset is a screening comparison and says so)."""
    domains: dict[str, Any] = {}
    for d in protocol.domains:
        names_a, stats_a = _scored(run_a, protocol, d.name, folds)
        names_b, stats_b = _scored(run_b, protocol, d.name, folds)
        order_a, order_b = np.argsort(names_a), np.argsort(names_b)
        if not np.array_equal(names_a[order_a], names_b[order_b]):
            raise ValueError(f"domain {d.name}: the two runs scored different recordings")
        groups, a = by_group(names_a[order_a], stats_a[order_a], d.group_regex)
        _, b = by_group(names_b[order_b], stats_b[order_b], d.group_regex)
        same = [i for i, c in enumerate(STAT_COLUMNS) if c.startswith("seen_") or c == "targets"]
        if not np.array_equal(a[:, same], b[:, same]):
            raise ValueError(f"domain {d.name}: the two runs scored different windows")
        counts = draw_counts(len(groups), protocol.draws, protocol.seed)
        report = bootstrap_report(a, counts, protocol.level, reference=b)
        ratio = {k: v for k, v in report["ratio_to_reference"].items() if k in RATIO_KEYS}
        domains[d.name] = {
            "groups": len(groups),
            "points_at_horizon": report["points_at_horizon"],
            "ratio_a_to_b": ratio,
        }
    scored = list(range(protocol.folds)) if folds is None else sorted(folds)
    return {
        "a": str(run_a),
        "b": str(run_b),
        "level": protocol.level,
        "folds": scored,
        "complete": folds is None or len(set(folds)) == protocol.folds,
        "domains": domains,
    }


def markdown_comparison(report: dict[str, Any]) -> str:
    """One block per domain: A / B at each horizon and for ADE, FDE."""
    folds = "" if report["complete"] else f", screening on folds {report['folds']} only"
    lines = [f"{report['a']} / {report['b']} (paired, {report['level']:.0%} intervals{folds})"]
    for name, d in report["domains"].items():
        r = d["ratio_a_to_b"]
        rmse = " / ".join(interval_text(r["rmse_m"][h], 3) for h in r["rmse_m"])
        points = " / ".join(str(p) for p in d["points_at_horizon"].values())
        lines.append(
            f"{name}: {d['groups']} groups, points {points}\n  RMSE 1-5 s {rmse}\n"
            f"  ADE {interval_text(r['ade_m'], 3)}, FDE {interval_text(r['fde_m'], 3)}"
        )
    return "\n".join(lines)
