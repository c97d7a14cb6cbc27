"""``citf data val-groups``: prints the chosen groups; bad input is one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from citf_cli.main import main
from tests.citf_core.sampling.test_balance import write_labels


def test_prints_the_balanced_groups(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_labels(
        tmp_path, {"1": (400, 100), "2": (100, 0), "3": (0, 30), "4": (50, 10), "5": (30, 10)}
    )
    code = main(["data", "val-groups", str(tmp_path), "--group-regex", r"rec-(\d+)_",
                 "--min-share", "0.1"])  # fmt: skip
    assert code == 0
    assert "val groups: 4,5" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--group-regex", "("], "not a regular expression"),
        (["--group-regex", r"(\d+)", "--max-groups", "0"], "--max-groups"),
        (["--group-regex", r"(\d+)", "--min-share", "0.9", "--max-share", "0.95"], "no set"),
        (["--group-regex", r"(\d+)", "--max-groups", "1000000"], "allow fewer groups"),
    ],
)
def test_bad_input_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    write_labels(tmp_path, {str(g): (400 - g, 100) for g in range(1, 41)})  # 2^40 sets
    assert main(["data", "val-groups", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_missing_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "val-groups", str(tmp_path / "nope"), "--group-regex", "(x)"]) == 2
    assert "no manifest.json" in capsys.readouterr().err
