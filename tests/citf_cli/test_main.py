"""The ``citf`` dispatcher: every subcommand is registered and explains itself."""

from __future__ import annotations

import subprocess
import sys

import pytest

from citf_cli.main import build_parser, main

COMMANDS = ("features", "data", "train", "evaluate", "export", "serve", "replay", "report")


def test_every_command_is_registered() -> None:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(COMMANDS) <= set(sub.choices)  # type: ignore[arg-type]


@pytest.mark.parametrize("command", [*COMMANDS, "data convert", "data sumo", "data samples"])
def test_help_explains_the_command(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*command.split(), "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: citf ") and len(out.splitlines()) > 4


def test_no_command_is_a_usage_error() -> None:
    proc = subprocess.run([sys.executable, "-m", "citf_cli"], capture_output=True, text=True)
    assert proc.returncode == 2 and "usage" in proc.stderr and "Traceback" not in proc.stderr


def test_a_message_across_lines_is_printed_on_one(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "two\nlines.pt"  # the message quotes the path
    assert main(["export", str(missing), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("citf export: error: "), err


def test_file_system_and_corrupt_file_errors_are_one_line(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "t.csv"
    table.write_text("t,vehicle_id,x,y,vx,vy,ax,ay\n0,1,0,0,1,0,0,0\n0.1,1,0.1,0,1,0,0,0\n")
    for argv in (
        ["features", str(table), "--out", str(tmp_path)],  # a directory: IsADirectoryError
        ["export", "--untrained", "--out", str(table)],  # a file: FileExistsError
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"citf {argv[0]}: error: "), err
