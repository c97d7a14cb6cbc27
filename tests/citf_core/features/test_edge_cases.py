"""The edge cases the feature issue names, each against the reference and both paths."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.features import (
    FEATURE_NAMES,
    FeatureConfig,
    IncrementalFeatures,
    compute_table_features,
)
from tests.citf_core.features.conftest import assert_matches_reference, run_incremental
from tests.citf_core.features.reference import Row
from tests.citf_core.features.scenes import as_arrays

CONFIG = FeatureConfig()
DT = 0.2


def _both(rows: list[Row]) -> tuple[np.ndarray, np.ndarray]:
    frame, ids, pos, vel, acc = as_arrays(rows)
    return compute_table_features(frame, ids, pos, vel, acc, DT, CONFIG), run_incremental(
        rows, DT, CONFIG
    )


def _check(rows: list[Row]) -> np.ndarray:
    batch, inc = _both(rows)
    np.testing.assert_array_equal(batch, inc)
    assert_matches_reference(batch, rows, DT, CONFIG)
    return batch


def _col(values: np.ndarray, name: str) -> np.ndarray:
    return values[:, FEATURE_NAMES.index(name)]


def test_empty_frame_and_empty_table() -> None:
    state = IncrementalFeatures(CONFIG, DT)
    out = state.step(0, [], np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    assert out.shape == (0, 23)
    empty = np.zeros((0, 2))
    assert compute_table_features(
        np.zeros(0, int), np.zeros(0, int), empty, empty, empty, DT
    ).shape == (0, 23)


def test_empty_frame_between_frames_keeps_the_window() -> None:
    state = IncrementalFeatures(CONFIG, DT)
    pos, vel = np.array([[0.0, 0], [10, 0]]), np.array([[10.0, 0], [0, 0]])
    first = state.step(0, [1, 2], pos, vel, np.zeros((2, 2)))
    state.step(1, [], np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    later = state.step(2, [1, 2], pos, vel, np.zeros((2, 2)))
    assert _col(later, "tet")[0] == pytest.approx(2 * DT) and _col(first, "tet")[
        0
    ] == pytest.approx(DT)
    assert _col(later, "bmi_degree")[0] == 2.0


def test_one_vehicle_has_the_defined_neutral_values() -> None:
    out = _check([(k, 7, 5.0 * k, 0.0, 25.0, 0.0, 0.5, 0.0) for k in range(5)])
    expected = {
        "ttc": 10.0,
        "tet": 0.0,
        "tit": 0.0,
        "srp": 0.0,
        "drv": 0.0,
        "bmi_degree": 0.0,
        "bmi_closeness": 0.0,
        "bmi_eigenvector": 0.0,
        "bmi_betweenness": 0.0,
        "bmi_power": 1.0,
        "bmi_katz": 1.0,
    }
    for name, value in expected.items():
        np.testing.assert_array_equal(_col(out, name), value, err_msg=name)
    assert not out[:, 11:].any()  # constant centralities: no rate of change


def test_two_vehicles_closing_in() -> None:
    rows = [
        (k, i, x0 + v * k * DT, 0.0, v, 0.0, 0.0, 0.0)
        for k in range(20)
        for i, (x0, v) in enumerate([(0.0, 20.0), (40.0, 10.0)])
    ]
    out = _check(rows)
    np.testing.assert_allclose(_col(out, "ttc")[:2], 4.0)  # 40 m at 10 m/s
    assert _col(out, "tet").max() > 0 and _col(out, "tit").max() > 0
    np.testing.assert_allclose(_col(out, "bmi_eigenvector"), 2**-0.5)


def test_disconnected_clusters() -> None:
    rows = [
        (k, 10 * c + i, 1000.0 * c + 12.0 * i + k, 3.5 * (i % 2), 5.0, 0.0, 0.0, 0.0)
        for k in range(6)
        for c in range(3)
        for i in range(3 + c)
    ]
    out = _check(rows)
    assert (_col(out, "bmi_eigenvector") > 0).all()


def test_all_vehicles_stationary() -> None:
    rows = [(k, i, 15.0 * i, 3.0 * (i % 3), 0.0, 0.0, 0.0, 0.0) for k in range(8) for i in range(6)]
    out = _check(rows)
    np.testing.assert_array_equal(_col(out, "ttc"), CONFIG.ttc_max_s)
    np.testing.assert_array_equal(_col(out, "srp"), 0.0)
    np.testing.assert_array_equal(_col(out, "drv"), 0.0)


def test_equal_velocities_have_no_risk() -> None:
    rows = [
        (k, i, 20.0 * i + 25.0 * k * DT, 3.5 * (i % 2), 25.0, 0.0, 0.3, 0.0)
        for k in range(8)
        for i in range(5)
    ]
    out = _check(rows)
    np.testing.assert_array_equal(_col(out, "ttc"), CONFIG.ttc_max_s)
    np.testing.assert_array_equal(_col(out, "srp"), 0.0)


def test_vehicles_entering_leaving_and_missing_frames() -> None:
    rows: list[Row] = []
    for k in range(40):
        rows.append((k, 1, 20.0 * k * DT, 0.0, 20.0, 0.0, 0.0, 0.0))
        if 5 <= k < 25:  # enters and leaves mid-window
            rows.append((k, 2, 30.0 + 15.0 * k * DT, 3.5, 15.0, 0.0, 0.0, 0.0))
        if k % 7 not in (3, 4):  # missing for two frames now and then
            rows.append((k, 3, 10.0 + 18.0 * k * DT, -3.5, 18.0, 0.1, -0.2, 0.0))
    out = _check(rows)
    ids = np.array([r[1] for r in rows])
    assert (_col(out, "bti_degree")[ids == 3] == 0).any()


def test_a_scene_of_150_vehicles() -> None:
    rng = np.random.default_rng(150)
    x0, lane = rng.uniform(0, 2000, 150), rng.integers(0, 5, 150)
    rows = [
        (
            k,
            i,
            x0[i] + 25.0 * k * DT + rng.normal(0, 0.2),
            3.7 * lane[i] + rng.normal(0, 0.1),
            25.0 + rng.normal(),
            rng.normal(0, 0.2),
            rng.normal(),
            0.0,
        )
        for k in range(3)
        for i in range(150)
    ]
    _check(rows)


def test_exactly_collinear_vehicles_split_shortest_paths_like_networkx() -> None:
    # Integer positions: NetworkX's exact float sums tie, and so does our tolerance.
    rows = [
        (0, i, float(x), float(y), 1.0, 0.0, 0.0, 0.0)
        for i, (x, y) in enumerate([(0, 0), (20, 0), (40, 0), (20, 30), (60, 0)])
    ]
    out = _check(rows)
    assert _col(out, "bmi_betweenness")[1] > 0


def test_coincident_vehicles_are_an_error_naming_ids_and_frame() -> None:
    rows = [
        (0, 1, 0.0, 0.0, 1, 0, 0, 0),
        (0, 2, 5.0, 0.0, 1, 0, 0, 0),
        (1, 1, 0.0, 0.0, 1, 0, 0, 0),
        (1, 2, 0.0, 0.0, 1, 0, 0, 0),
    ]
    frame, ids, pos, vel, acc = as_arrays(rows)
    with pytest.raises(ValueError, match=r"coincident vehicles 1 and 2 at frame 1"):
        compute_table_features(frame, ids, pos, vel, acc, DT)
    state = IncrementalFeatures(CONFIG, DT)
    state.step(0, [1, 2], pos[:2], vel[:2], acc[:2])
    with pytest.raises(ValueError, match=r"coincident vehicles 1 and 2 at frame 1"):
        state.step(1, [1, 2], pos[2:], vel[2:], acc[2:])


def test_duplicate_vehicle_in_a_frame_is_an_error() -> None:
    frame, ids = np.array([0, 0]), np.array([4, 4])
    pos = np.array([[0.0, 0], [1, 0]])
    with pytest.raises(ValueError, match="vehicle id 4 appears twice in frame 0"):
        compute_table_features(frame, ids, pos, pos, pos, DT)
