"""A small samples folder shared by the training tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig
from citf_core.sampling.pipeline import SplitRule, write_samples
from tests.citf_core.sampling.test_pipeline import _table

TINY_CITF = {
    "embed_dim": 8,
    "gcn_dim": 8,
    "encoder_dim": 8,
    "encoder_heads": 2,
    "lstm_dim": 8,
    "stream_dim": 8,
    "lean_heads": 2,
    "lean_rank": 4,
    "decoder_dim": 16,
    "decoder_groups": 4,
}


@pytest.fixture(scope="session")
def samples_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("samples")
    recs = [(f"r{i}", _table(f"r{i}", n=6)) for i in range(3)]
    rule = SplitRule(by="recording", val_groups=("r1",), test_groups=("r2",))
    write_samples(recs, out, SamplerConfig(), FeatureConfig(), rule, stride=2)
    return out
