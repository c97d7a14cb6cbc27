"""``citf replay`` against a real ``citf serve`` process: summary, JSON, user errors."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from citf_cli.commands.replay import load_source
from citf_cli.main import main
from service.client import ReplayConfig, run_replay
from service.client.replay import plan_sessions
from tests.ops.servers import Replica, start_replica, stop, wait_ready, write_recording
from tests.service.conftest import model_dir

__all__ = ["model_dir"]


@pytest.fixture(scope="module")
def server(model_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Replica]:
    replica = start_replica(model_dir, "r1", tmp_path_factory.mktemp("replay") / "serve.log")
    try:
        wait_ready(replica)
        yield replica
    finally:
        stop(replica.proc)


@pytest.mark.parametrize("transport", ["http", "ws"])
def test_replay_prints_and_writes_the_summary(
    server: Replica, tmp_path: Path, transport: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = write_recording(tmp_path / "rec.parquet", seconds=8.0, lanes=2, per_lane=2)
    out = tmp_path / "summary.json"
    argv = [
        "replay", str(rec), "--url", server.url, "--sessions", "2", "--rate", "5",
        "--speed", "8", "--offset", "0.5", "--transport", transport, "--json", str(out),
        "--no-progress",
    ]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(out.read_text())
    # Session 0 sends 0.0 ... 8.0 s at 5 Hz (41), session 1 starts 0.5 s later (38).
    assert summary["sessions"] == 2 and summary["requests"] == 41 + 38
    assert summary["ok"] == summary["requests"] and summary["errors"] == {}
    lat = summary["latency_ms"]
    assert 0 < lat["p50"] <= lat["p90"] <= lat["p99"] <= lat["max"]
    # 4 vehicles, predicted from 3 s on; scored while 5 s of future remain (t <= 3 s).
    assert summary["scored"] > 0 and summary["ade_m"] > 0 and summary["fde_m"] > 0
    assert summary["lost"] == summary["resumes"] == 0
    printed = capsys.readouterr().out
    assert "requests 79, ok 79, errors: none" in printed and "ADE" in printed


@pytest.mark.parametrize("max_paths", [None, 1, 3])
def test_the_replay_asks_for_max_paths(
    server: Replica, tmp_path: Path, max_paths: int | None
) -> None:
    # predicted from 3 s on, scored while 5 s of future remain: t in [3, 4] s
    rec = write_recording(tmp_path / "rec.parquet", seconds=9.0, lanes=2, per_lane=2)
    plans = plan_sessions(load_source(rec, None, None).recordings, 1, rate_hz=5.0)
    config = ReplayConfig(server.url, speed=20.0, max_paths=max_paths)
    counts: list[int] = []

    def on_answer(_plan: Any, _scene: Any, answer: Any) -> None:
        assert answer.status == 200
        counts.extend(len(o["predicted_paths"]) for o in answer.body["objects"])

    result = asyncio.run(run_replay(plans, config, on_answer=on_answer))
    assert result.sessions[0].accuracy.count > 0  # the most probable path is still scored
    # young tracks get one kinematic path; the network's answers have 9 modes
    assert counts and max(counts) == (9 if max_paths is None else max_paths)


def test_user_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = write_recording(tmp_path / "rec.parquet", seconds=2.0, lanes=1, per_lane=1)
    assert main(["replay", str(tmp_path / "none.parquet"), "--url", "http://x"]) == 2
    assert main(["replay", str(rec), "--url", "ftp://x"]) == 2
    assert main(["replay", str(rec), "--url", "http://x", "--sessions", "0"]) == 2
    assert main(["replay", str(rec), "--url", "http://x", "--offset", "5", "--sessions", "2"]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 4 and all(e.startswith("citf replay: error: ") for e in errors)
    for extra, message in [
        (["--timeout", "nan"], "timeout"),  # a traceback from anyio
        (["--timeout", "0"], "timeout"),  # every request failed, blamed on the service
        (["--duration", "nan"], "duration"),
        (["--offset", "-5"], "offset"),
        (["--max-paths", "0"], "max paths"),
        (["--url", "http://127.0.0.1:99999"], "port 99999"),  # an OverflowError group
        (["--url", "http://[::1"], "not a valid URL"),
    ]:
        args = ["replay", str(rec), "--url", "http://127.0.0.1:9", "--no-progress", *extra]
        assert main(args) == 2, extra
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and message in err, err


def test_an_unreachable_service_is_an_error(tmp_path: Path) -> None:
    rec = write_recording(tmp_path / "rec.parquet", seconds=0.3, lanes=1, per_lane=1)
    url = "http://127.0.0.1:9"  # discard port: nothing listens
    assert main(["replay", str(rec), "--url", url, "--speed", "10", "--no-progress"]) == 2
