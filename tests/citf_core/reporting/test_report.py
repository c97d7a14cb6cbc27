"""``citf report`` builds the page and figures from evaluation JSONs it was given."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from citf_cli.main import main
from citf_core.reporting.tables import relative_to, rmse_table


def _result(name: str, scale: float) -> dict:
    return {
        "model": name,
        "samples": 10,
        "rmse_m": {h: scale * int(h) for h in "12345"},
        "ade_m": scale,
        "fde_m": 2 * scale,
        "min_ade_m": scale / 2,
        "min_fde_m": scale,
        "nll": 1.0,
        "maneuver_accuracy": {"lateral": 0.9, "longitudinal": 0.8},
    }


def test_tables_show_every_horizon_and_the_paper_reference() -> None:
    rows = [dict(_result("a", 1.0), label="A"), dict(_result("b", 2.0), label="B")]
    table = rmse_table(rows)
    assert (
        "| A |" in table and "5.00" in table and "CITF (paper, NGSIM)" in table and "2.82" in table
    )
    rel = relative_to(rows, rows[1])
    assert "-50.0%" in rel and "+0.0%" in rel


def test_report_command_writes_markdown_and_pngs(tmp_path: Path) -> None:
    for name, scale in (("cv", 2.0), ("citf", 1.0)):
        (tmp_path / f"{name}.json").write_text(json.dumps(_result(name, scale)))
    spec = {
        "title": "Results",
        "intro": "hello",
        "base": str(tmp_path),
        "sections": [
            {
                "title": "Main",
                "paper_reference": True,
                "relative_to": "CV",
                "results": [
                    {"path": "cv.json", "label": "CV"},
                    {"path": "citf.json", "label": "CITF"},
                ],
            }
        ],
        "notes": "honest notes",
    }
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(json.dumps(spec))
    out, figs = tmp_path / "docs" / "results.md", tmp_path / "docs" / "figures"
    out.parent.mkdir()
    assert (
        main(["report", "--spec", str(spec_path), "--out", str(out), "--figures", str(figs)]) == 0
    )
    page = out.read_text()
    assert "## Main" in page and "| CITF |" in page and "-50.0%" in page and "honest notes" in page
    assert "![RMSE per horizon](figures/rmse-0.png)" in page
    assert (figs / "rmse-0.png").read_bytes()[:4] == b"\x89PNG"


def test_a_missing_result_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(
        json.dumps(
            {
                "base": str(tmp_path),
                "sections": [{"title": "x", "results": [{"path": "nope.json"}]}],
            }
        )
    )
    assert (
        main(
            [
                "report",
                "--spec",
                str(spec),
                "--out",
                str(tmp_path / "r.md"),
                "--figures",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "cannot read evaluation JSON" in capsys.readouterr().err


def test_a_failing_spec_leaves_the_page_and_its_figures_as_they_were(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name, scale in (("cv", 2.0), ("citf", 1.0)):
        (tmp_path / f"{name}.json").write_text(json.dumps(_result(name, scale)))
    results = [{"path": "cv.json", "label": "CV"}, {"path": "citf.json", "label": "CITF"}]
    good = {"base": str(tmp_path), "sections": [{"title": "A", "results": results[:1]}]}
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(good))
    out, figs = tmp_path / "docs" / "results.md", tmp_path / "docs" / "figures"
    out.parent.mkdir()
    args = ["report", "--spec", str(spec), "--out", str(out), "--figures", str(figs)]
    assert main(args) == 0
    page, figure = out.read_text(), (figs / "rmse-0.png").read_bytes()
    for bad in (
        # its first section's figure was drawn over the old one before the second failed
        {**good, "sections": [{"title": "A", "results": results}, {"title": "B",
                              "results": [{"path": "nope.json"}]}]},
        {**good, "sections": ["not an object"]},  # TypeError
        [1, 2],  # AttributeError
        {**good, "notes": 5},
    ):  # fmt: skip
        spec.write_text(json.dumps(bad))
        capsys.readouterr()
        assert main(args) == 2, bad
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("citf report: error: "), err
        assert out.read_text() == page and (figs / "rmse-0.png").read_bytes() == figure
        assert sorted(p.name for p in out.parent.iterdir()) == ["figures", "results.md"]
    elsewhere = tmp_path / "elsewhere"  # figures outside the page's folder: a ../ link
    spec.write_text(json.dumps(good))
    assert main([*args[:-1], str(elsewhere)]) == 0
    assert "](../elsewhere/rmse-0.png)" in out.read_text()
