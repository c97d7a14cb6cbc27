"""Progress on stderr: a bar on a terminal, a plain line every interval elsewhere."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from citf_cli.main import main
from citf_cli.progress import Progress
from tests.citf_cli.test_data_convert import ngsim_csv


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_off_a_terminal_a_line_at_most_every_interval() -> None:
    log, clock = io.StringIO(), Clock()
    with Progress("features", "frame", 650, stream=log, clock=clock, interval_s=30.0) as bar:
        for _ in range(650):  # 8 frames a second for 81.25 s
            clock.now += 0.125
            bar.update(1)
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert lines == ["features: 240/650 frame (37%), 30 s", "features: 480/650 frame (74%), 60 s",
                     "features: 650/650 frame (100%), 81 s"]  # fmt: skip


def test_a_short_run_or_a_disabled_bar_prints_nothing() -> None:
    log, clock = io.StringIO(), Clock()
    for enabled in (True, False):
        with Progress("rows written", "rows", stream=log, clock=clock, enabled=enabled) as bar:
            clock.now += 29.0
            bar.update(1000)
    with Progress("x", "rows", stream=log, clock=Clock(), enabled=False) as bar:
        bar.update(1)
    assert log.getvalue() == ""


def test_on_a_terminal_a_tqdm_bar() -> None:
    term = Terminal()
    with Progress("samples", "recording", 3, stream=term) as bar:
        bar.update(3)
    assert "samples" in term.getvalue() and "3/3" in term.getvalue()


def test_data_convert_writes_no_carriage_returns_into_a_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = ngsim_csv(tmp_path / "trajectories.csv", range(100, 150))
    argv = ["data", "convert", "--format", "ngsim", str(src), "--out", str(tmp_path / "t.csv")]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "\r" not in err and err.splitlines() == [ln for ln in err.splitlines() if "wrote" in ln]
