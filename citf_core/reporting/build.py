"""Build docs/results.md and its figures from a report spec and evaluation JSONs.

A spec (JSON) lists sections, each with its evaluation JSONs and labels, and optionally
a model and samples to draw example scenes from. The spec lives in the repository so that
``citf report --spec docs/results.spec.json`` rebuilds the page from the runs it names.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch

from citf_core.io import atomic_path, partial_path
from citf_core.reporting.cv_tables import cv_caption, cv_figure, cv_table
from citf_core.reporting.figures import rmse_figure, scene_figure
from citf_core.reporting.tables import relative_to, rmse_table


def _read_result(
    entry: dict[str, Any], base: Path, file_kind: str, what: str, keys: tuple[str, ...]
) -> Any:
    """The JSON file (a ``file_kind``) an entry of the spec names, refused unless it is a
    ``what``: an object holding ``keys``."""
    path = base / entry["path"]
    try:
        result = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read {file_kind}: {exc}") from exc
    missing = [k for k in keys if not isinstance(result, dict) or k not in result]
    if missing:
        raise ValueError(f"{path}: not a {what} (no {missing[0]!r})")
    return result


def _load(entry: dict[str, Any], base: Path) -> dict[str, Any]:
    result = _read_result(
        entry, base, "evaluation JSON", "citf evaluate result", ("rmse_m", "ade_m", "samples")
    )
    return {
        **result,
        "label": entry.get("label", result.get("model")),
        "data_label": entry.get("data", ""),
    }


def _link(written: Path, figures: Path, page_dir: Path) -> str:
    """The page's link to a figure written into the staging folder, once it is moved to
    ``figures`` (which may lie outside the page's folder)."""
    return Path(os.path.relpath(figures / written.name, page_dir)).as_posix()


def _load_cv(entry: dict[str, Any], base: Path) -> dict[str, Any]:
    report = _read_result(entry, base, "cv report", "citf cv report", ("domains",))
    return {**report, "label": entry.get("label", report.get("recipe", {}).get("name"))}


def _cv_section(
    section: dict[str, Any], base: Path, figures: Path, page_dir: Path, index: int, staged: Path
) -> list[str]:
    reports = [_load_cv(e, base) for e in section["cv_results"]]
    lines: list[str] = []
    for domain in reports[0]["domains"]:
        lines += [f"### {domain}", "", cv_caption(reports, domain), "", cv_table(reports, domain)]
        fig = cv_figure(reports, domain, staged / f"cv-{index}-{domain}.png")
        lines += ["", f"![{domain} RMSE per horizon]({_link(fig, figures, page_dir)})", ""]
    return lines


def _calibration_section(
    section: dict[str, Any], base: Path, figures: Path, page_dir: Path, index: int, staged: Path
) -> list[str]:
    from citf_core.reporting.calibration import calibration_table, reliability_figure

    reports = [_load_cv(e, base) for e in section["calibration_results"]]
    lines: list[str] = []
    for domain in reports[0]["domains"]:
        lines += [f"### {domain}", "", calibration_table(reports, domain)]
        fig = reliability_figure(reports, domain, staged / f"reliability-{index}-{domain}.png")
        lines += ["", f"![{domain} reliability]({_link(fig, figures, page_dir)})", ""]
    return lines


def _section(
    section: dict[str, Any], base: Path, figures: Path, page_dir: Path, index: int, staged: Path
) -> list[str]:
    lines = [f"## {section['title']}", ""]
    if section.get("text"):
        lines += [section["text"], ""]
    if "cv_results" in section:
        return lines + _cv_section(section, base, figures, page_dir, index, staged)
    if "calibration_results" in section:
        return lines + _calibration_section(section, base, figures, page_dir, index, staged)
    if "results" not in section:  # a section of text only
        return lines
    results = [_load(e, base) for e in section["results"]]
    lines += [rmse_table(results, with_paper=section.get("paper_reference", False)), ""]
    ref_label = section.get("relative_to")
    if ref_label:
        ref = next((r for r in results if r["label"] == ref_label), None)
        if ref is None:
            raise ValueError(f"section {section['title']!r}: no result labelled {ref_label!r}")
        lines += [f"RMSE change against {ref_label}:", "", relative_to(results, ref), ""]
    if section.get("figure", True):
        fig = rmse_figure(results, staged / f"rmse-{index}.png")
        lines += [f"![RMSE per horizon]({_link(fig, figures, page_dir)})", ""]
    return lines


def _examples(
    spec: dict[str, Any], base: Path, figures: Path, page_dir: Path, staged: Path
) -> list[str]:
    from citf_core.evaluation.run import load_any_model
    from citf_core.model.inputs import predict, wants_scene
    from citf_core.sampling.shards import load_split

    model = load_any_model(str(base / spec["model"]))
    samples = load_split(base / spec["samples"], spec.get("split", "test"))
    rng = np.random.default_rng(spec.get("seed", 0))
    lat = samples.tensors["lateral"].numpy()
    # one lane change if there is any, the rest at random: the interesting cases first
    changing = np.flatnonzero(lat != 0)
    picks = (
        list(rng.choice(changing, size=min(1, changing.size), replace=False))
        if changing.size
        else []
    )
    picks += list(rng.choice(len(samples), size=spec.get("count", 3) - len(picks), replace=False))
    lines = ["## Example scenes", "", spec.get("text", ""), ""]
    for k, i in enumerate(picks):
        batch = samples.batch(slice(int(i), int(i) + 1))  # the figure draws the window
        model_input = samples.batch_for(slice(int(i), int(i) + 1), wants_scene(model.module))
        with torch.no_grad():
            pred = predict(model.module, model_input)
        p: dict[str, Any] = {
            f: getattr(pred, f)[0].numpy() for f in ("mu_m", "sigma_m", "rho", "mode_prob")
        }
        p["names"] = pred.mode_names
        fields = ("kinematics", "agent_mask", "history_mask", "future_xy_m", "future_mask")
        s = {f: getattr(batch, f)[0].numpy() for f in fields}
        vid, t = int(samples.tensors["vehicle_id"][int(i)]), float(samples.tensors["t_s"][int(i)])
        title = f"{samples.recording[int(i)]}, vehicle {vid}, t = {t:.1f} s"
        fig = scene_figure(s, p, title, staged / f"scene-{k}.png")
        lines += [f"![{title}]({_link(fig, figures, page_dir)})", ""]
    return lines


def build_report(spec_path: Path, out: Path, figures: Path) -> Path:
    """Write the results page ``out`` (and PNGs under ``figures``) from ``spec_path``."""
    try:
        spec = json.loads(spec_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{spec_path}: cannot read report spec: {exc}") from exc
    if not isinstance(spec, dict):
        raise ValueError(f"{spec_path}: a report spec is a JSON object")
    base = Path(spec.get("base", ".")).resolve() if "base" in spec else Path.cwd()
    # figures are drawn into a staging folder and moved, and the page written, only once
    # every section has built: a failing spec leaves the previous page and figures as they were
    staged = partial_path(figures)
    shutil.rmtree(staged, ignore_errors=True)
    staged.mkdir(parents=True)
    try:
        lines = [f"# {spec.get('title', 'Results')}", "", spec.get("intro", ""), ""]
        for i, section in enumerate(spec.get("sections", [])):
            lines += _section(section, base, figures, out.parent, i, staged)
        if spec.get("examples"):
            lines += _examples(spec["examples"], base, figures, out.parent, staged)
        if spec.get("notes"):
            lines += ["## Notes", "", spec["notes"], ""]
        lines += [f"*Built by `citf report --spec {spec_path.as_posix()}`.*", ""]
        with atomic_path(out) as partial:
            partial.write_text("\n".join(lines))
            figures.mkdir(parents=True, exist_ok=True)
            for png in staged.iterdir():
                png.replace(figures / png.name)
    finally:
        shutil.rmtree(staged, ignore_errors=True)
    return out
