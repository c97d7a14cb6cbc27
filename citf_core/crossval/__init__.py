"""Cross-validated evaluation of a training recipe by recording group (``citf cv``)."""

from citf_core.crossval.protocol import Domain, Protocol, Recipe, Stage
from citf_core.crossval.run import run_cv

__all__ = ["Domain", "Protocol", "Recipe", "Stage", "run_cv"]
