"""atomic_path: an output is replaced whole on success and untouched on failure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from citf_core.io import atomic_path, partial_path


class WriteFailedError(Exception):
    pass


def test_a_file_replaces_the_old_one_and_no_partial_stays(tmp_path: Path) -> None:
    out = tmp_path / "table.csv"
    out.write_text("old")
    with atomic_path(out) as partial:
        assert partial.name == ".table.partial.csv"  # the suffix a writer goes by
        partial.write_text("new")
        assert out.read_text() == "old"  # nothing is visible before the block ends
    assert out.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


@pytest.mark.parametrize("existing", [None, "old"])
def test_a_failure_leaves_the_output_as_it_was_and_no_partial(
    tmp_path: Path, existing: str | None
) -> None:
    out = tmp_path / "result.npz"
    if existing is not None:
        out.write_text(existing)
    with pytest.raises(WriteFailedError), atomic_path(out) as partial:
        np.savez(partial, x=np.zeros(3))
        raise WriteFailedError
    assert (out.read_text() if out.exists() else None) == existing
    assert not partial.exists() and sorted(tmp_path.iterdir()) == ([out] if existing else [])


def test_a_folder_is_replaced_whole(tmp_path: Path) -> None:
    out = tmp_path / "samples"
    out.mkdir()
    (out / "stale.bin").write_text("x")
    with atomic_path(out) as partial:
        partial.mkdir()
        (partial / "manifest.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"]
    assert not partial_path(out).exists()


def test_a_failed_folder_is_removed(tmp_path: Path) -> None:
    out = tmp_path / "samples"
    with pytest.raises(WriteFailedError), atomic_path(out) as partial:
        (partial / "train").mkdir(parents=True)
        raise WriteFailedError
    assert list(tmp_path.iterdir()) == []


def test_a_partial_left_by_a_killed_run_is_cleared_first(tmp_path: Path) -> None:
    out = tmp_path / "tracks.parquet"
    partial_path(out).write_text("half")
    with atomic_path(out) as partial:
        assert not partial.exists()
        partial.write_text("whole")
    assert out.read_text() == "whole"
