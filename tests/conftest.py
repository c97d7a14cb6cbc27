"""Checks that hold for every test of the suite."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import torch


@pytest.fixture(autouse=True)
def _grad_mode_is_not_leaked() -> Iterator[None]:
    """Library code must scope torch.no_grad(); a global switch breaks every later test."""
    yield
    if not torch.is_grad_enabled():
        torch.set_grad_enabled(True)
        pytest.fail("the code under test left torch's grad mode off (use `with torch.no_grad()`)")
