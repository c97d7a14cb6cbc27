"""``citf replay`` on a service-only install: a missing extra is one line naming it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from citf_cli.commands.replay import needs_extras
from citf_cli.errors import CliError

ROOT = Path(__file__).resolve().parents[2]

# Imports of the blocked modules fail as they would where the extra is not installed.
SERVICE_ONLY = """
import sys
for name in ("pandas", "pyarrow", "tqdm", "commonroad"):
    sys.modules[name] = None
from citf_cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def test_without_pandas_replay_names_the_data_extra(tmp_path: Path) -> None:
    rec = tmp_path / "rec.parquet"
    rec.write_bytes(b"not read: pandas is missing")
    argv = ["replay", str(rec), "--url", "http://127.0.0.1:9", "--no-progress"]
    proc = subprocess.run(
        [sys.executable, "-c", SERVICE_ONLY, *argv],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "citf replay: error: " in proc.stderr and "pip install 'citf[data]'" in proc.stderr


def test_only_known_third_party_modules_become_user_errors() -> None:
    with pytest.raises(CliError, match=r"citf\[service\]"), needs_extras():
        raise ModuleNotFoundError("No module named 'websockets'", name="websockets")
    with pytest.raises(ModuleNotFoundError), needs_extras():  # a bug of ours stays a bug
        raise ModuleNotFoundError("No module named 'citf_core.nope'", name="citf_core.nope")


def run_blocked(blocked: tuple[str, ...], argv: list[str]) -> subprocess.CompletedProcess[str]:
    script = SERVICE_ONLY.replace('("pandas", "pyarrow", "tqdm", "commonroad")', repr(blocked))
    return subprocess.run(
        [sys.executable, "-c", script, *argv], capture_output=True, text=True, cwd=ROOT,
        timeout=120,
    )  # fmt: skip


def test_a_bag_replays_without_pandas_and_without_rosbags_names_the_data_extra(
    tmp_path: Path,
) -> None:
    from tests.citf_core.data.bags import write_bag

    bag = write_bag(tmp_path / "bag", seconds=0.5)
    argv = ["replay", str(bag), "--url", "http://127.0.0.1:9", "--no-progress"]
    # Read without the table readers: it gets as far as the (absent) service.
    proc = run_blocked(("pandas", "pyarrow", "tqdm", "commonroad"), argv)
    assert proc.returncode == 2 and "no request succeeded" in proc.stderr, proc.stderr
    for missing, extra in (("rosbags", "data"), ("mcap", "data")):
        record = ["--record", str(tmp_path / "out.mcap")]
        proc = run_blocked((missing,), argv + record)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
        assert f"pip install 'citf[{extra}]'" in proc.stderr and missing in proc.stderr
