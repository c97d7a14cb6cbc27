"""Markdown tables and a figure of cross-validation reports (``citf cv``'s cv.json)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from citf_core.reporting.tables import HORIZONS


def interval_text(entry: dict[str, Any], digits: int = 2) -> str:
    """'value [low, high]' of a {"value", "ci"} entry ('–' without a value)."""
    value, (low, high) = entry["value"], entry["ci"]
    if value is None:
        return "–"
    if low is None:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def _points(reports: list[dict[str, Any]], domain: str) -> dict[str, int]:
    """The points per horizon, the same for every report (they score the same windows)."""
    points = [r["domains"][domain]["points_at_horizon"] for r in reports]
    if any(p != points[0] for p in points):
        labels = [r["label"] for r in reports]
        raise ValueError(f"domain {domain}: {labels} were scored on different windows")
    return points[0]


def cv_table(reports: list[dict[str, Any]], domain: str) -> str:
    """One row per report: RMSE per horizon with its interval, ADE, FDE, minADE, NLL,
    maneuver accuracy, and RMSE at 5 s and ADE over constant velocity's."""
    points = _points(reports, domain)
    head = "| recipe | " + " | ".join(f"{h} s" for h in HORIZONS)
    head += " | ADE | FDE | minADE | NLL | lat / lon acc | RMSE 5 s / CV | ADE / CV |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    row = ["points", *(f"{points[h]:,}" for h in HORIZONS), *["–"] * 7]
    lines.append("| " + " | ".join(row) + " |")
    for r in reports:
        d = r["domains"][domain]
        m, ratio = d["metrics"], d["ratio_to_cv"]
        acc = m["maneuver_accuracy"]
        cells = [r["label"], *(interval_text(m["rmse_m"][h]) for h in HORIZONS)]
        cells += [interval_text(m[k]) for k in ("ade_m", "fde_m", "min_ade_m", "nll")]
        cells.append(f"{acc['lateral']['value']:.3f} / {acc['longitudinal']['value']:.3f}")
        cells += [interval_text(ratio["rmse_m"]["5"], 3), interval_text(ratio["ade_m"], 3)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cv_caption(reports: list[dict[str, Any]], domain: str) -> str:
    """What the table rests on: recordings, groups, windows, folds, interval level, draws."""
    r = reports[0]
    d, p = r["domains"][domain], r["protocol"]
    folds = "all folds" if all(x["complete"] for x in reports) else "not all folds (screening)"
    return (
        f"{domain}: {d['recordings']} recordings in {d['groups']} groups, {d['windows']:,} "
        f"windows, {p['folds']} folds by recording group ({folds}); brackets: "
        f"{round(100 * p['level'])} % interval of a bootstrap over recording groups "
        f"({p['draws']} draws)."
    )


def cv_figure(reports: list[dict[str, Any]], domain: str, out: Path) -> Path:
    """RMSE against the horizon with interval bars, one line per report."""
    from citf_core.reporting.figures import _pyplot, save_rmse_axes

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    x = [int(h) for h in HORIZONS]
    for k, r in enumerate(reports):
        entries = [r["domains"][domain]["metrics"]["rmse_m"][h] for h in HORIZONS]
        y: list[float] = []
        low: list[float] = []
        high: list[float] = []
        for e in entries:
            v = e["value"] if e["value"] is not None else float("nan")
            lo, hi = (v, v) if e["ci"][0] is None else e["ci"]
            y, low, high = [*y, v], [*low, v - lo], [*high, hi - v]
        shift = [h + 0.06 * (k - len(reports) / 2) for h in x]
        ax.errorbar(shift, y, yerr=[low, high], marker="o", capsize=3, label=r["label"])
    ax.set_title(f"{domain}: cross-validated RMSE")
    return save_rmse_axes(plt, fig, ax, out)
