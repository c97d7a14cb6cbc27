"""The packages' comments describe the present: dates and machine names live in the docs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("citf_core", "service", "citf_cli")
# the benchmarks print measurements; their comments and docstrings carry none either
DATELESS = (*PACKAGES, "bench")
# dates, the VMs measurements were taken on, and sessions' history
HISTORY = re.compile(r"20\d\d-\d\d-\d\d|Intel VM|AMD EPYC|earlier session|sessions before")


@pytest.mark.parametrize("package", DATELESS)
def test_no_dates_or_machines_in_the_code(package: str) -> None:
    hits = [
        f"{path.relative_to(ROOT)}:{i}: {line.strip()}"
        for path in sorted((ROOT / package).rglob("*.py"))
        for i, line in enumerate(path.read_text().splitlines(), start=1)
        if HISTORY.search(line)
    ]
    assert hits == [], "measurements belong in docs/performance.md:\n" + "\n".join(hits)


def _files_with(text: str) -> list[str]:
    return sorted(
        str(path.relative_to(ROOT))
        for package in PACKAGES
        for path in (ROOT / package).rglob("*.py")
        if text in path.read_text()
    )


@pytest.mark.parametrize(
    ("text", "home"),
    [
        (".partial", ["citf_core/io.py"]),  # write-then-rename: citf_core.io.atomic_path
        ("str(exc).strip().splitlines()", []),  # an exception's first line: errors.one_line
        ('"ngsim", "highd"', ["citf_core/data/formats.py"]),  # the list of native formats
    ],
)
def test_one_implementation_of_each_job(text: str, home: list[str]) -> None:
    assert _files_with(text) == home
