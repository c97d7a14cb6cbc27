"""Markdown tables of evaluation results (pure functions over result dicts)."""

from __future__ import annotations

from typing import Any

HORIZONS = ("1", "2", "3", "4", "5")
# RMSE (m) at 1..5 s on NGSIM as the paper reports it (Tables "short-term" / "long-term").
PAPER_NGSIM = {
    "CITF (paper, NGSIM)": (0.30, 0.81, 1.42, 2.04, 2.82),
    "CS-LSTM (paper, NGSIM)": (0.61, 1.27, 2.09, 3.10, 4.37),
}


def _fmt(value: Any, digits: int = 2) -> str:
    return "–" if value is None else f"{float(value):.{digits}f}"


def rmse_table(results: list[dict[str, Any]], with_paper: bool = True) -> str:
    """RMSE per horizon, ADE/FDE, minADE/minFDE, NLL and samples, one row per result."""
    head = "| model | data | samples | " + " | ".join(f"{h} s" for h in HORIZONS)
    head += " | ADE | FDE | minADE | minFDE | NLL |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in results:
        cells = [r.get("label", r.get("model", "?")), r.get("data_label", ""), str(r["samples"])]
        cells += [_fmt(r["rmse_m"].get(h)) for h in HORIZONS]
        cells += [_fmt(r[k]) for k in ("ade_m", "fde_m", "min_ade_m", "min_fde_m", "nll")]
        lines.append("| " + " | ".join(cells) + " |")
    if with_paper:
        for name, values in PAPER_NGSIM.items():
            cells = [name, "NGSIM (different data)", "–", *(_fmt(v) for v in values), *["–"] * 5]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def relative_to(results: list[dict[str, Any]], reference: dict[str, Any]) -> str:
    """Change of RMSE per horizon against a reference result, in percent."""
    head = "| model | " + " | ".join(f"{h} s" for h in HORIZONS) + " |"
    lines = [head, "|" + "---|" * (len(HORIZONS) + 1)]
    for r in results:
        cells = [r.get("label", r.get("model", "?"))]
        for h in HORIZONS:
            ours, ref = r["rmse_m"].get(h), reference["rmse_m"].get(h)
            cells.append("–" if not ours or not ref else f"{100.0 * (ours - ref) / ref:+.1f}%")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
