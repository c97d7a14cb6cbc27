"""Shared checks of the feature tests."""

from __future__ import annotations

import dataclasses

import numpy as np

from citf_core.features import FEATURE_NAMES, FeatureConfig, IncrementalFeatures
from tests.citf_core.features.reference import Row, reference_features
from tests.citf_core.features.scenes import as_arrays

RTOL = 1e-6


def run_incremental(rows: list[Row], dt_s: float, config: FeatureConfig) -> np.ndarray:
    """(R, 23) features of the rows, one frame at a time, in row order."""
    frame, ids, pos, vel, acc = as_arrays(rows)
    state = IncrementalFeatures(config, dt_s)
    out = np.zeros((len(rows), len(FEATURE_NAMES)))
    for k in np.unique(frame):
        idx = np.flatnonzero(frame == k)
        out[idx] = state.step(int(k), list(ids[idx]), pos[idx], vel[idx], acc[idx])
    return out


def assert_matches_reference(
    got: np.ndarray, rows: list[Row], dt_s: float, config: FeatureConfig
) -> None:
    """Every feature within RTOL of the NetworkX reference.

    A time derivative of a centrality inherits the rounding of the values it differences,
    so its absolute tolerance scales with the largest such value over the table / dt^order.
    """
    ref_map = reference_features(rows, dt_s, dataclasses.asdict(config))
    ref = np.array([ref_map[(r[0], r[1])] for r in rows]).reshape(-1, len(FEATURE_NAMES))
    scale = np.abs(ref[:, 5:11]).max(axis=0, initial=1.0) if len(rows) else np.ones(6)
    atol = np.concatenate([np.full(11, 1e-12), 1e-9 * scale / dt_s, 1e-9 * scale / dt_s**2])
    for j, name in enumerate(FEATURE_NAMES):
        np.testing.assert_allclose(got[:, j], ref[:, j], rtol=RTOL, atol=atol[j], err_msg=name)
