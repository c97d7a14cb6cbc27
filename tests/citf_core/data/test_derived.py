"""Names of derived copies: every kind finds its original, and only known kinds count."""

from __future__ import annotations

import pytest

from citf_core.data.derived import (
    DERIVED_KINDS,
    derived_kind,
    derived_name,
    is_derived,
    original_name,
)


@pytest.mark.parametrize("kind", DERIVED_KINDS)
def test_a_copy_names_its_kind_and_its_original(kind: str) -> None:
    name = derived_name("US101-3_1@250m", kind)
    assert name == f"US101-3_1@250m~{kind}"
    assert derived_kind(name) == kind and is_derived(name)
    assert original_name(name) == "US101-3_1@250m"


def test_originals_and_unknown_marks_are_not_copies() -> None:
    for name in ("a", "a~", "scene~other", "x~mirrorx"):
        assert derived_kind(name) == "" and not is_derived(name) and original_name(name) == name
    with pytest.raises(ValueError, match="one of"):
        derived_name("a", "blur")
