"""SamplerConfig records: what manifests and checkpoints store, and what older ones lack."""

from __future__ import annotations

import pytest

from citf_core.sampling import SamplerConfig


def test_a_record_round_trips_and_a_missing_one_takes_the_models_grid() -> None:
    recorded = SamplerConfig(max_neighbors=5, neighbor_radius_m=40.0)
    assert SamplerConfig.from_record(recorded.to_dict(), 0.1, 30, 50) == recorded
    older = SamplerConfig.from_record(None, 0.1, 30, 50)
    assert (older.dt_s, older.history_steps, older.future_steps) == (0.1, 30, 50)
    assert older.max_neighbors == SamplerConfig().max_neighbors


def test_for_model_takes_a_record_on_the_models_grid_and_refuses_others() -> None:
    recorded = SamplerConfig(max_neighbors=5)
    assert SamplerConfig.for_model(recorded.to_dict(), 0.2, 16, 25) == recorded
    assert SamplerConfig.for_model(None, 0.1, 30, 50).history_steps == 30
    with pytest.raises(ValueError, match="is not the model's"):
        SamplerConfig.for_model(recorded.to_dict(), 0.1, 30, 50)
    with pytest.raises(ValueError, match=r"not valid: .*radius"):
        SamplerConfig.for_model({"radius": 3.0}, 0.2, 16, 25)
    with pytest.raises(ValueError, match="must be an object"):
        SamplerConfig.for_model("0.2", 0.2, 16, 25)
