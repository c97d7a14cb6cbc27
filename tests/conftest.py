"""Checks that hold for every test of the suite."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
import torch

# Admission refuses a request whose expected wait passes the deadline (200 ms by default).
# On a CI runner busy with the suite itself that would turn functional tests into 503s;
# tests of admission set their own deadline. Servers the tests start inherit this.
os.environ.setdefault("CITF_DEADLINE_MS", "10000")


@pytest.fixture(autouse=True)
def _grad_mode_is_not_leaked() -> Iterator[None]:
    """Library code must scope torch.no_grad(); a global switch breaks every later test."""
    yield
    if not torch.is_grad_enabled():
        torch.set_grad_enabled(True)
        pytest.fail("the code under test left torch's grad mode off (use `with torch.no_grad()`)")
