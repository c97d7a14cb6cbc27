"""citf report renders cross-validation reports: per domain a table with intervals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from citf_core.crossval import Recipe, run_cv
from citf_core.reporting.build import build_report
from tests.citf_core.crossval.test_run import _protocol, domains

__all__ = ["domains"]


def test_cv_section_has_points_intervals_and_ratios(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    for name in ("cv", "idm"):
        run_cv(_protocol(domains), Recipe(name, name), tmp_path / name)
    spec = {
        "title": "R",
        "sections": [
            {
                "title": "Cross-validated",
                "text": "why",
                "cv_results": [
                    {"path": str(tmp_path / "cv" / "cv.json"), "label": "CV"},
                    {"path": str(tmp_path / "idm" / "cv.json"), "label": "IDM"},
                ],
            },
            {"title": "Text only", "text": "a note"},
        ],
    }
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    page = build_report(tmp_path / "spec.json", tmp_path / "r.md", tmp_path / "fig").read_text()
    assert "### highway" in page and "### urban" in page and "## Text only" in page
    idm_row = next(line for line in page.splitlines() if line.startswith("| IDM |"))
    assert idm_row.count("[") >= 5  # an interval on every horizon with points
    assert "| points |" in page and "8 recordings in 4 groups" in page
    assert (tmp_path / "fig" / "cv-0-highway.png").is_file()


def test_reports_on_different_windows_are_refused(domains: dict[str, Path], tmp_path: Path) -> None:
    run_cv(_protocol(domains), Recipe("cv", "cv"), tmp_path / "all")
    run_cv(_protocol(domains), Recipe("cv", "cv"), tmp_path / "some", folds=[0])
    spec = {
        "sections": [
            {
                "title": "x",
                "cv_results": [
                    {"path": str(tmp_path / "all" / "cv.json")},
                    {"path": str(tmp_path / "some" / "cv.json")},
                ],
            }
        ]
    }
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    with pytest.raises(ValueError, match="scored on different windows"):
        build_report(tmp_path / "spec.json", tmp_path / "r.md", tmp_path / "fig")
    assert not (tmp_path / "r.md").exists()


def test_calibration_section_has_coverage_ece_and_a_reliability_diagram(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    from citf_core.crossval.protocol import Stage
    from tests.citf_core.crossval.test_run import TINY_CITF

    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    recipe = Recipe("tiny", "citf", (Stage(("real",), train),), select="last")
    run_cv(_protocol(domains), recipe, tmp_path / "tiny")
    spec = {
        "title": "R",
        "sections": [
            {
                "title": "Calibration",
                "calibration_results": [{"path": str(tmp_path / "tiny" / "cv.json"), "label": "T"}],
            }
        ],
    }
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    page = build_report(tmp_path / "spec.json", tmp_path / "r.md", tmp_path / "fig").read_text()
    row = next(line for line in page.splitlines() if line.startswith("| T |"))
    assert row.count("[") == 7  # coverage at 1 and 2 sigma, three ECEs, MR, brier-minFDE
    assert "inside 1 σ (Gaussian 0.393)" in page
    assert (tmp_path / "fig" / "reliability-0-highway.png").is_file()
    report = json.loads((tmp_path / "tiny" / "cv.json").read_text())
    bins = report["domains"]["urban"]["mode_reliability"]
    assert bins and sum(b["share"] for b in bins) == pytest.approx(1.0)
