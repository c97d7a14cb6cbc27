"""What a test needs from the machine (a binary, shared data): skipped where it is missing,
failed where the ``CI`` environment variable is set, since CI must run it."""

from __future__ import annotations

import os

import pytest


def require(present: bool, what: str) -> None:
    """Go on if ``present``; else fail under CI and skip elsewhere, saying ``what`` is
    missing (e.g. "the nginx binary (apt-get install nginx)")."""
    if present:
        return
    if os.environ.get("CI"):
        pytest.fail(f"CI is set, so this test must run, but it lacks {what}", pytrace=False)
    pytest.skip(f"needs {what}")
