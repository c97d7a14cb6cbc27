"""Whether a model's probabilities and uncertainties mean something: a table of the
calibration metrics of cross-validation reports and a reliability diagram per domain."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from citf_core.reporting.cv_tables import interval_text

_NONE = {"value": None, "ci": [None, None]}
# A calibrated 2-D Gaussian holds 1 - exp(-k^2 / 2) of the points within k sigma.
GAUSSIAN_INSIDE = {"1": 0.393, "2": 0.865}


def calibration_table(reports: list[dict[str, Any]], domain: str) -> str:
    """One row per report: share of future points inside the chosen mode's 1- and 2-sigma
    ellipses, expected calibration error of the lateral, longitudinal and joint (mode)
    probabilities, miss rate at 2 m and brier-minFDE."""
    head = (
        "| recipe | inside 1 σ (Gaussian 0.393) | inside 2 σ (0.865) | ECE lateral | "
        "ECE longitudinal | ECE mode | MR 2 m | brier-minFDE |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in reports:
        m = r["domains"][domain]["metrics"]
        inside, ece = m.get("inside_sigma", {}), m.get("maneuver_ece", {})
        cells = [r["label"], *(interval_text(inside.get(k, _NONE), 3) for k in ("1", "2"))]
        cells += [interval_text(ece.get(h, _NONE), 3) for h in ("lateral", "longitudinal", "mode")]
        cells += [interval_text(m.get("miss_rate_2m", _NONE), 3)]
        cells += [interval_text(m.get("brier_min_fde_m", _NONE))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reliability_figure(reports: list[dict[str, Any]], domain: str, out: Path) -> Path:
    """Accuracy of the most probable mode against its probability, per confidence bin
    (marker area by the bin's share of targets), with the diagonal of a calibrated model."""
    from citf_core.reporting.figures import _pyplot, save_axes

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 4.5))
    ax.plot([0, 1], [0, 1], color="grey", linestyle="--", linewidth=1, label="calibrated")
    for r in reports:
        bins = r["domains"][domain].get("mode_reliability") or []
        if not bins:
            continue
        x = [b["confidence"] for b in bins]
        y = [b["accuracy"] for b in bins]
        size = [20 + 400 * b["share"] for b in bins]
        (line,) = ax.plot(x, y, marker="", label=r["label"])
        ax.scatter(x, y, s=size, color=line.get_color(), alpha=0.6)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("probability of the most probable mode")
    ax.set_ylabel("share of targets whose maneuver it is")
    ax.set_title(f"{domain}: reliability of the mode probabilities")
    return save_axes(plt, fig, ax, out)
