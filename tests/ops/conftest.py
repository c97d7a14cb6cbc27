"""Fixtures of the operations tests: the untrained model, a synthetic recording."""

from __future__ import annotations

from pathlib import Path

import pytest

from citf_cli.commands.replay import load_recordings
from service.client import Recording
from tests.ops.servers import write_recording
from tests.service.conftest import model, model_dir

__all__ = ["model", "model_dir"]


@pytest.fixture(scope="session")
def recording_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_recording(tmp_path_factory.mktemp("recordings") / "synthetic.parquet")


@pytest.fixture(scope="session")
def recording(recording_path: Path) -> Recording:
    (only,) = load_recordings(recording_path, None)
    return only
