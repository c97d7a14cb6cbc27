"""Batch and incremental paths against the NetworkX reference, and against each other."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from citf_core.features import FeatureConfig, compute_table_features
from tests.citf_core.features.conftest import assert_matches_reference, run_incremental
from tests.citf_core.features.scenes import as_arrays, random_tracks


def _batch(rows: list, dt_s: float, config: FeatureConfig) -> np.ndarray:
    frame, ids, pos, vel, acc = as_arrays(rows)
    return compute_table_features(frame, ids, pos, vel, acc, dt_s, config)


@pytest.mark.parametrize("seed", range(8))
def test_batch_matches_reference_on_random_scenes(seed: int) -> None:
    rows = random_tracks(seed)
    config = FeatureConfig()
    assert_matches_reference(_batch(rows, 0.2, config), rows, 0.2, config)


@pytest.mark.parametrize("seed", range(4))
def test_incremental_matches_reference_on_random_scenes(seed: int) -> None:
    rows = random_tracks(100 + seed, dt_s=0.1)
    config = FeatureConfig(graph_radius_m=30.0, window_s=1.0)
    assert_matches_reference(run_incremental(rows, 0.1, config), rows, 0.1, config)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_vehicles=st.integers(1, 20),
    p_missing=st.floats(0.0, 0.5),
    window_s=st.sampled_from([0.2, 1.0, 3.0]),
)
def test_incremental_and_batch_agree_bit_for_bit(
    seed: int, n_vehicles: int, p_missing: float, window_s: float
) -> None:
    rows = random_tracks(seed, n_vehicles=n_vehicles, n_frames=30, p_missing=p_missing)
    config = FeatureConfig(window_s=window_s)
    np.testing.assert_array_equal(run_incremental(rows, 0.2, config), _batch(rows, 0.2, config))


def test_row_order_of_the_table_does_not_matter() -> None:
    rows = random_tracks(7)
    config = FeatureConfig()
    perm = np.random.default_rng(0).permutation(len(rows))
    shuffled = [rows[i] for i in perm]
    # Within a frame the vehicle order changes float rounding (eigh, Floyd-Warshall) only.
    np.testing.assert_allclose(
        _batch(shuffled, 0.2, config), _batch(rows, 0.2, config)[perm], rtol=1e-9, atol=1e-8
    )


def test_string_vehicle_ids_work_in_both_paths() -> None:
    rows = random_tracks(3, n_vehicles=5)
    frame, ids, pos, vel, acc = as_arrays(rows)
    names = np.array([f"car-{i}" for i in ids], dtype=object)
    got = compute_table_features(frame, names, pos, vel, acc, 0.2)
    np.testing.assert_array_equal(got, _batch(rows, 0.2, FeatureConfig()))
