"""The incremental state: rejected input leaves it unchanged, memory stays bounded."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from citf_core.features import (
    FEATURE_NAMES,
    FeatureConfig,
    IncrementalFeatures,
    compute_table_features,
)
from tests.citf_core.features.scenes import as_arrays, random_tracks

DT = 0.2


def _frames(rows: list) -> list[tuple[int, list, np.ndarray, np.ndarray, np.ndarray]]:
    frame, ids, pos, vel, acc = as_arrays(rows)
    out = []
    for k in np.unique(frame):
        idx = np.flatnonzero(frame == k)
        out.append((int(k), list(ids[idx]), pos[idx], vel[idx], acc[idx]))
    return out


BAD_STEPS = {
    "frame not after the last": lambda f: (f[0] - 1, *f[1:]),
    "duplicate id": lambda f: (f[0], [f[1][0]] * len(f[1]), *f[2:]),
    "nan position": lambda f: (f[0], f[1], np.full_like(f[2], np.nan), *f[3:]),
    "coincident": lambda f: (f[0], f[1], np.zeros_like(f[2]), *f[3:]),
    "wrong shape": lambda f: (f[0], f[1], f[2][:, :1], *f[3:]),
}


@pytest.mark.parametrize("bad", list(BAD_STEPS))
def test_rejected_step_leaves_the_state_unchanged(bad: str) -> None:
    frames = _frames(random_tracks(5, n_vehicles=8, p_missing=0.0))
    clean, dirty = (
        IncrementalFeatures(FeatureConfig(), DT),
        IncrementalFeatures(FeatureConfig(), DT),
    )
    for k, step in enumerate(frames):
        expected = clean.step(*step)
        if k == 10:
            with pytest.raises(ValueError):
                dirty.step(*BAD_STEPS[bad](step))
        np.testing.assert_array_equal(dirty.step(*step), expected)


def test_a_copy_steps_as_the_original_and_shares_no_state_with_it() -> None:
    frames = _frames(random_tracks(5, n_vehicles=8, p_missing=0.2))
    state = IncrementalFeatures(FeatureConfig(), DT)
    for step in frames[:20]:
        state.step(*step)
    twin, reference = state.copy(), copy.deepcopy(state)
    twin.forget([frames[20][1][0]])  # the copy diverges: forgets one, steps on
    for step in frames[20:30]:
        twin.step(*step)
    for step in frames[20:]:  # the original steps as if the copy never existed
        np.testing.assert_array_equal(state.step(*step), reference.step(*step))


def test_state_of_vehicles_that_left_is_dropped() -> None:
    state = IncrementalFeatures(FeatureConfig(), DT)
    for k in range(500):  # a stream of vehicles, each present for 20 frames
        ids = [k // 20 * 10 + j for j in range(3)]
        pos = np.array([[50.0 * j + k, 0.0] for j in range(3)])
        state.step(k, ids, pos, np.ones((3, 2)), np.zeros((3, 2)))
    assert len(state.tracked_ids) <= 3 * 3
    assert state._slots.capacity == 64  # rows are reused, not grown


def test_forget_drops_a_vehicle_immediately() -> None:
    state = IncrementalFeatures(FeatureConfig(), DT)
    pos = np.array([[0.0, 0.0], [10.0, 0.0]])
    state.step(0, ["a", "b"], pos, np.zeros((2, 2)), np.zeros((2, 2)))
    state.forget(["a", "unknown"])
    assert state.tracked_ids == ["b"]
    out = state.step(1, ["a", "b"], pos, np.zeros((2, 2)), np.zeros((2, 2)))
    assert out[0, FEATURE_NAMES.index("bmi_degree")] == 1.0  # a starts afresh
    assert out[1, FEATURE_NAMES.index("bmi_degree")] == 2.0


def test_long_critical_recording_sums_stay_exact() -> None:
    # 3000 frames at TTC = 2 s: prefix sums of tit wrap around uint64 in the batch path.
    n = 3000
    frame = np.repeat(np.arange(n), 2)
    ids = np.tile([1, 2], n)
    pos = np.tile([[0.0, 0.0], [10.0, 0.0]], (n, 1))
    vel = np.tile([[5.0, 0.0], [0.0, 0.0]], (n, 1))
    batch = compute_table_features(frame, ids, pos, vel, np.zeros_like(pos), DT)
    tit = batch[:, FEATURE_NAMES.index("tit")]
    np.testing.assert_allclose(tit[-2:], DT * 16 * 1.0, rtol=1e-12)
    state = IncrementalFeatures(FeatureConfig(), DT)
    for k in range(n):
        last = state.step(k, [1, 2], pos[:2], vel[:2], np.zeros((2, 2)))
    np.testing.assert_array_equal(last, batch[-2:])
