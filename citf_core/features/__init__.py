"""Perceived-safety indices and behaviour criteria of ``shared/spec/FEATURES.md``.

Two entry points, one implementation: :func:`compute_table_features` for a whole track
table and :class:`IncrementalFeatures` for one frame at a time (the service). Both return
the 23 values of :data:`FEATURE_NAMES` per vehicle and agree bit for bit.
"""

from citf_core.features.batch import compute_table_features
from citf_core.features.config import (
    BEHAVIOUR_NAMES,
    CENTRALITY_NAMES,
    FEATURE_NAMES,
    FEATURE_SCHEMA_VERSION,
    OUTPUT_COLUMNS,
    SAFETY_NAMES,
    FeatureConfig,
)
from citf_core.features.incremental import IncrementalFeatures

__all__ = [
    "BEHAVIOUR_NAMES",
    "CENTRALITY_NAMES",
    "FEATURE_NAMES",
    "FEATURE_SCHEMA_VERSION",
    "OUTPUT_COLUMNS",
    "SAFETY_NAMES",
    "FeatureConfig",
    "IncrementalFeatures",
    "compute_table_features",
]
