"""one_line: the message of an exception as one line of a CLI or log message."""

from __future__ import annotations

import pytest

from citf_core.errors import one_line


@pytest.mark.parametrize(
    ("exc", "first_only", "line"),
    [
        (ValueError("bad  value\n  in row 3"), False, "bad value in row 3"),
        (ValueError("  bad value\n  in row 3\n"), True, "bad value"),
        (
            RuntimeError("Error(s) in loading state_dict:\n\tMissing key(s)"),
            True,
            "Error(s) in loading state_dict:",
        ),
        (KeyError(), False, "KeyError"),
        (OSError("   "), True, "OSError"),
    ],
)
def test_one_line(exc: BaseException, first_only: bool, line: str) -> None:
    assert one_line(exc, first_only=first_only) == line
