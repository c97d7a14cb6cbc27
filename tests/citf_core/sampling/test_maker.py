"""The sample maker on synthetic recordings: frames, futures, features, chunking."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.features import FeatureConfig, compute_table_features
from citf_core.sampling import SamplerConfig, grid_recording, make_samples
from citf_core.sampling.maker import SampleSet
from citf_core.sampling.missing import drop_and_refill, dropped_steps


def _recording(n_vehicles: int = 6, seconds: float = 20.0, hz: float = 10.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    t, ids, kin, heading = [], [], [], []
    for v in range(n_vehicles):
        start = rng.uniform(0, seconds / 3)
        times = np.arange(start, seconds, 1 / hz)
        speed, y0, x0 = rng.uniform(10, 30), 3.5 * (v % 3), 30.0 * v
        x = x0 + speed * times + 0.3 * np.sin(times)
        vx = speed + 0.3 * np.cos(times)
        k = np.stack([x, np.full_like(x, y0), vx, 0 * x, -0.3 * np.sin(times), 0 * x], 1)
        (
            t.append(times),
            ids.append(np.full(times.size, v)),
            kin.append(k),
            heading.append(0 * times),
        )
    return grid_recording(
        "r",
        np.concatenate(t),
        np.concatenate(ids),
        np.concatenate(kin),
        np.concatenate(heading),
        np.full(sum(map(len, t)), np.nan),
        0.2,
    )


def _all(rec, **kw) -> list[SampleSet]:
    return list(make_samples(rec, SamplerConfig(), FeatureConfig(), **kw))


def test_every_sample_has_full_history_and_a_future() -> None:
    sets = _all(_recording())
    assert sets and all(s.inputs.history_mask[:, 0].all() for s in sets)
    assert all(s.future_mask[:, 0].all() for s in sets)
    lengths = np.concatenate([s.future_mask.sum(1) for s in sets])
    assert lengths.max() == 25 and lengths.min() < 25  # cut-short futures are kept, masked


def test_future_of_a_straight_vehicle_lies_on_its_x_axis() -> None:
    rec = _recording(n_vehicles=1)
    for s in _all(rec):
        fut = s.future_xy_m[0][s.future_mask[0]]
        np.testing.assert_allclose(fut[:, 1], 0.0, atol=1e-9)
        assert (np.diff(fut[:, 0]) > 0).all()
        assert s.inputs.kinematics[0, 0, -1, :2] == pytest.approx([0.0, 0.0])


def test_features_are_the_scene_features_on_the_grid() -> None:
    rec = _recording()
    kin = rec.kinematics
    feats = compute_table_features(rec.k, rec.vehicle_id, kin[:, :2], kin[:, 2:4], kin[:, 4:6], 0.2)
    lookup = {(int(v), int(k)): f for v, k, f in zip(rec.vehicle_id, rec.k, feats, strict=True)}
    for s in _all(rec)[:5]:
        for b in range(s.size):
            k_now = round(s.t_s[b] / 0.2)
            want = np.stack(
                [lookup[(int(s.vehicle_id[b]), k)] for k in range(k_now - 15, k_now + 1)]
            )
            np.testing.assert_array_equal(s.inputs.safety[b, 0], want[:, :5])
            np.testing.assert_array_equal(s.inputs.behaviour[b, 0], want[:, 5:])


def test_chunking_does_not_change_any_sample() -> None:
    rec = _recording(seed=3)
    a, b = _all(rec, chunk_frames=500), _all(rec, chunk_frames=7)
    assert [s.t_s[0] for s in a] == [s.t_s[0] for s in b]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.inputs.safety, y.inputs.safety)
        np.testing.assert_array_equal(x.inputs.behaviour, y.inputs.behaviour)
        np.testing.assert_array_equal(x.future_xy_m, y.future_xy_m)


@pytest.mark.parametrize("k", [3, 5, 8])
def test_dropped_frames_are_refilled(k: int) -> None:
    s = _all(_recording(n_vehicles=2))[0].inputs
    out = drop_and_refill(s, k, 0.2)
    steps = dropped_steps(16, k)
    assert steps.size == k
    kept = np.setdiff1d(np.arange(16), steps)
    np.testing.assert_array_equal(out.kinematics[:, :, kept], s.kinematics[:, :, kept])
    # the target moves almost linearly: refilled positions are close to the true ones
    np.testing.assert_allclose(
        out.kinematics[:, 0, steps, 0], s.kinematics[:, 0, steps, 0], atol=0.5
    )
    assert out.history_mask[:, 0].all()


def test_short_history_windows_are_the_young_tracks_only() -> None:
    rec = _recording(seed=5)
    full = {
        (int(v), round(t, 3))
        for s in _all(rec, stride=1)
        for v, t in zip(s.vehicle_id, s.t_s, strict=True)
    }
    short = _all(rec, short_history_steps=6, stride=1)
    assert short
    for s in short:
        seen = s.scene.history_mask[s.scene.targets].sum(1)
        assert ((seen >= 6) & (seen < 16)).all()
        assert (s.inputs.history_mask[:, 0].sum(1) == seen).all()  # the window's slot 0 too
        assert s.future_mask[:, 0].all()
        # the target frame of a young track: at its current position, along its motion
        assert s.inputs.kinematics[:, 0, -1, :2] == pytest.approx(np.zeros((s.size, 2)))
        assert (s.inputs.kinematics[:, 0, -1, 2] > 0).all()
        assert np.abs(s.inputs.kinematics[:, 0, -1, 3]).max() < 1e-9
    keys = {(int(v), round(t, 3)) for s in short for v, t in zip(s.vehicle_id, s.t_s, strict=True)}
    assert not keys & full  # no window is both
    # a young track's windows start once it has been seen for 6 steps (1 s)
    first = {}
    for v, t in sorted(keys, key=lambda p: p[1]):
        first.setdefault(v, t)
    starts = {int(v): round(float(rec.k[rec.vehicle_id == v].min()) * 0.2, 3) for v in first}
    assert all(first[v] == pytest.approx(starts[v] + 1.0) for v in first)


@pytest.mark.parametrize("steps", [1, 16, 20])
def test_short_history_outside_the_window_is_refused(steps: int) -> None:
    with pytest.raises(ValueError, match="short_history_steps"):
        _all(_recording(), short_history_steps=steps)
