"""The packages' comments describe the present: dates and machine names live in the docs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("citf_core", "service", "citf_cli")
# dates, the VMs measurements were taken on, and sessions' history
HISTORY = re.compile(r"20\d\d-\d\d-\d\d|Intel VM|AMD EPYC|earlier session|sessions before")


@pytest.mark.parametrize("package", PACKAGES)
def test_no_dates_or_machines_in_the_code(package: str) -> None:
    hits = [
        f"{path.relative_to(ROOT)}:{i}: {line.strip()}"
        for path in sorted((ROOT / package).rglob("*.py"))
        for i, line in enumerate(path.read_text().splitlines(), start=1)
        if HISTORY.search(line)
    ]
    assert hits == [], "measurements belong in docs/performance.md:\n" + "\n".join(hits)
