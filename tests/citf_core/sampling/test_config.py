"""SamplerConfig records: what manifests and checkpoints store, and what older ones lack."""

from __future__ import annotations

from citf_core.sampling import SamplerConfig


def test_a_record_round_trips_and_a_missing_one_takes_the_models_grid() -> None:
    recorded = SamplerConfig(max_neighbors=5, neighbor_radius_m=40.0)
    assert SamplerConfig.from_record(recorded.to_dict(), 0.1, 30, 50) == recorded
    older = SamplerConfig.from_record(None, 0.1, 30, 50)
    assert (older.dt_s, older.history_steps, older.future_steps) == (0.1, 30, 50)
    assert older.max_neighbors == SamplerConfig().max_neighbors
