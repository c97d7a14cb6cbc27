"""The README's and docs/client.md's Python examples, run as written against a real server
serving the shipped default model (what ``make run`` serves), only the port changed."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.service.serve import running_server

ROOT = Path(__file__).resolve().parents[2]
URL = "http://127.0.0.1:8000"  # the examples' URL: make run's


def python_blocks(doc: Path) -> list[str]:
    """The ```python blocks of ``doc`` that use the client."""
    blocks = re.findall(r"^```python\n(.*?)^```", doc.read_text(), re.S | re.M)
    return [b for b in blocks if "citf_client" in b]


@pytest.fixture(scope="module")
def default_url() -> Iterator[str]:
    with running_server(ROOT / "models" / "citf-default") as port:
        yield f"http://127.0.0.1:{port}"


def run_example(code: str, url: str) -> str:
    assert URL in code, "an example names make run's URL"
    proc = subprocess.run(
        [sys.executable, "-c", code.replace(URL, url)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_the_readme_example_gets_the_models_prediction_on_its_first_request(
    default_url: str,
) -> None:
    (code,) = python_blocks(ROOT / "README.md")
    assert len([line for line in code.splitlines() if line.strip()]) <= 10
    lines = run_example(code, default_url).splitlines()
    assert [line.split()[:2] for line in lines] == [["1", "model"], ["2", "model"]]
    assert code in python_blocks(ROOT / "docs" / "client.md")  # one example, both places


def test_every_example_of_docs_client_runs(default_url: str) -> None:
    blocks = python_blocks(ROOT / "docs" / "client.md")
    assert len(blocks) >= 3
    for code in blocks:
        assert run_example(code, default_url).strip(), code
