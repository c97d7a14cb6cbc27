"""Outputs written whole or not at all: a reader never finds half a file or folder."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def partial_path(path: Path) -> Path:
    """The hidden sibling :func:`atomic_path` writes first: ``.name.partial.suffix``, so a
    writer that picks its format by the suffix (Parquet, CSV, ``.npz``) still sees it."""
    return path.with_name(f".{path.stem}.partial{path.suffix}")


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield :func:`partial_path` of ``path`` to write (a file or a folder); when the block
    succeeds it replaces ``path``, when it raises it is removed and ``path`` is untouched."""
    partial = partial_path(path)
    _remove(partial)  # left by a run that was killed
    try:
        yield partial
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)  # a folder is replaced whole, not merged
        partial.replace(path)
    finally:
        _remove(partial)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)
