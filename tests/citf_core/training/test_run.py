"""Samples folders of one training: cut with one sampler and one feature configuration."""

from __future__ import annotations

import pytest

from citf_core.sampling import SamplerConfig
from citf_core.training.run import check_same_windows


def _manifest(**sampler: float) -> dict:
    return {"sampler": SamplerConfig(**sampler).to_dict(), "features": {"k": 1}}  # type: ignore[arg-type]


def test_a_field_the_older_samples_predate_counts_at_its_default() -> None:
    older = _manifest()
    del older["sampler"]["neighbor_ahead_scale"]
    check_same_windows({"new": _manifest(), "old": older})
    with pytest.raises(ValueError, match=r"differ in \['neighbor_ahead_scale'\]"):
        check_same_windows({"ahead": _manifest(neighbor_ahead_scale=3.0), "old": older})


def test_other_differences_are_refused() -> None:
    with pytest.raises(ValueError, match=r"different features configurations"):
        check_same_windows({"a": _manifest(), "b": {**_manifest(), "features": {"k": 2}}})
