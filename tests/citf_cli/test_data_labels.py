"""``citf data plot-labels``: a PNG of a recording's labelled tracks; bad input exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from citf_cli.main import main
from citf_core.reporting.labels import pick_tracks
from citf_core.sampling.shards import SampleTensors, SceneTable


def test_draws_a_recording(samples_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "labels.png"
    assert (
        main(["data", "plot-labels", str(samples_dir), "--recording", "r0", "--out", str(out)]) == 0
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--recording", "nope"], "no samples of recording 'nope'"),
        (["--recording", "r0", "--tracks", "0"], "--tracks"),
    ],
)
def test_bad_input_is_one_line(
    samples_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    out = tmp_path / "x.png"
    assert main(["data", "plot-labels", str(samples_dir), *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()


def test_tracks_with_turns_and_lane_changes_come_first() -> None:
    ids = np.array([1, 1, 2, 2, 2, 3])
    lateral = np.array([0, 0, 0, 1, 2, 1])
    tensors = {"vehicle_id": torch.from_numpy(ids), "lateral": torch.from_numpy(lateral)}
    no_scenes = SceneTable({}, torch.zeros(0, dtype=torch.long), torch.zeros(0, dtype=torch.long))
    samples = SampleTensors(tensors, np.full(6, "rec"), no_scenes)
    assert pick_tracks(samples, "rec", 2) == [2, 3]
