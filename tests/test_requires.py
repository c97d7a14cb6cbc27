"""tests.requires: a missing binary or data set skips a test, but fails it under CI."""

from __future__ import annotations

import pytest

from tests.requires import require


def test_present_goes_on() -> None:
    require(True, "nothing")


def test_missing_skips_without_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="needs the thing"):
        require(False, "the thing")


def test_missing_fails_under_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match=r"CI is set.*the thing"):
        require(False, "the thing")
