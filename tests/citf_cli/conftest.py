"""Fixtures the CLI tests share with the training tests."""

from tests.citf_core.training.conftest import samples_dir

__all__ = ["samples_dir"]
