"""FeatureConfig records: round trip, defaults, and a record of another schema refused."""

from __future__ import annotations

import pytest

from citf_core.features import FeatureConfig
from citf_core.features.config import FEATURE_SCHEMA_VERSION


def test_a_record_round_trips_and_none_gives_the_defaults() -> None:
    config = FeatureConfig(ttc_max_s=8.0)
    assert FeatureConfig.from_record(config.to_dict()) == config
    assert FeatureConfig.from_record(None) == FeatureConfig()


def test_a_record_of_another_schema_version_is_refused() -> None:
    record = {**FeatureConfig().to_dict(), "schema_version": FEATURE_SCHEMA_VERSION + 1}
    with pytest.raises(ValueError, match="feature schema version"):
        FeatureConfig.from_record(record)
