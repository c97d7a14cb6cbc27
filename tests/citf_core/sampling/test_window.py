"""Target frame, neighbour selection and sample building."""

from __future__ import annotations

import numpy as np

from citf_core.sampling import SamplerConfig, SceneHistory, build_samples
from citf_core.sampling.frame import rotation, target_heading, to_target_frame, to_world_frame
from citf_core.sampling.window import nearest_neighbors


def _scene(positions: np.ndarray, velocity: np.ndarray, h: int = 16) -> SceneHistory:
    """Vehicles moving at constant velocity; positions (V, 2) are the current ones."""
    v = positions.shape[0]
    steps = np.arange(-h + 1, 1) * 0.2
    xy = positions[:, None, :] + velocity[:, None, :] * steps[None, :, None]
    kin = np.concatenate(
        [xy, np.broadcast_to(velocity[:, None], (v, h, 2)), np.zeros((v, h, 2))], -1
    )
    feats = np.arange(v * h * 23, dtype=float).reshape(v, h, 23)
    return SceneHistory(np.arange(v), kin, feats, np.ones((v, h), bool), np.full(v, np.nan))


def test_frames_round_trip_and_heading_rules() -> None:
    rng = np.random.default_rng(0)
    heading = rng.uniform(-np.pi, np.pi, 5)
    origin = rng.normal(size=(5, 2)) * 100
    pts = rng.normal(size=(5, 7, 2)) * 30
    local = to_target_frame(pts, origin, rotation(heading), is_position=True)
    np.testing.assert_allclose(to_world_frame(local, origin, heading), pts, atol=1e-9)
    hist = np.zeros((3, 16, 2))
    hist[1, :, 0] = np.linspace(-3, 0, 16)  # slow but moved 3 m along +x
    got = target_heading(
        hist, np.array([[0.0, 5.0], [0.1, 0.1], [0.0, 0.0]]), np.array([9.0, 9.0, 0.7]), 1.0
    )
    np.testing.assert_allclose(got, [np.pi / 2, 0.0, 0.7])


def test_neighbours_are_nearest_within_radius_and_padded() -> None:
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [-5.0, 0.0], [100.0, 0.0], [30.0, 3.0]])
    rows = nearest_neighbors(pos, np.array([0, 3]), np.zeros(2), SamplerConfig(max_neighbors=3))
    assert rows.tolist() == [[2, 1, 4], [-1, -1, -1]]


def test_neighbours_ahead_count_nearer_by_the_ahead_scale() -> None:
    # target 0 heading along +y: 30 m ahead, 12 m behind, 3.5 m beside, 120 m ahead
    pos = np.array([[5.0, 5.0], [5.0, 35.0], [5.0, -7.0], [8.5, 5.0], [5.0, 125.0]])
    heading = np.array([np.pi / 2])
    plain = nearest_neighbors(pos, np.array([0]), heading, SamplerConfig(max_neighbors=4))
    assert plain.tolist() == [[3, 2, 1, -1]]  # 120 m is outside the 50 m radius
    ahead = SamplerConfig(max_neighbors=4, neighbor_ahead_scale=3.0)
    assert nearest_neighbors(pos, np.array([0]), heading, ahead).tolist() == [[3, 1, 2, 4]]
    assert nearest_neighbors(pos, np.array([0]), -heading, ahead).tolist() == [[3, 2, 1, -1]]


def test_neighbours_across_count_farther_by_the_lateral_scale() -> None:
    # target 0 heading along +y: 9 m ahead in its lane, 7 m beside, 30 m ahead two lanes over
    pos = np.array([[5.0, 5.0], [5.0, 14.0], [12.0, 5.0], [12.0, 35.0], [5.0, 40.0]])
    heading = np.array([np.pi / 2])
    plain = nearest_neighbors(pos, np.array([0]), heading, SamplerConfig(max_neighbors=3))
    assert plain.tolist() == [[2, 1, 3]]
    lanes = SamplerConfig(max_neighbors=3, neighbor_lateral_scale=3.0)  # 21 m beside
    assert nearest_neighbors(pos, np.array([0]), heading, lanes).tolist() == [[1, 2, 4]]
    both = SamplerConfig(max_neighbors=3, neighbor_ahead_scale=3.0, neighbor_lateral_scale=3.0)
    # 3 m, 11.7 m (35 m ahead), 21 m, and sqrt(10^2 + 21^2) = 23.3 m two lanes over
    assert nearest_neighbors(pos, np.array([0]), heading, both).tolist() == [[1, 4, 2]]


def test_samples_are_in_the_target_frame() -> None:
    pos = np.array([[0.0, 0.0], [20.0, 3.5], [500.0, 0.0]])
    vel = np.array([[0.0, 10.0], [0.0, 10.0], [5.0, 0.0]])  # heading north
    s = build_samples(_scene(pos, vel), np.array([0, 2]), SamplerConfig(max_neighbors=2))
    np.testing.assert_allclose(s.heading_rad, [np.pi / 2, 0.0])
    target = s.kinematics[0, 0]
    np.testing.assert_allclose(target[-1, :4], [0, 0, 10, 0], atol=1e-9)  # forward speed 10
    np.testing.assert_allclose(target[0, :2], [-30, 0], atol=1e-9)  # 3 s behind
    np.testing.assert_allclose(s.kinematics[0, 1, -1, :2], [3.5, -20], atol=1e-9)  # ahead-right
    assert s.agent_mask.tolist() == [[True, True, False], [True, False, False]]
    assert not s.kinematics[1, 1:].any() and not s.history_mask[1, 1:].any()
    np.testing.assert_array_equal(s.safety[0, 1], _scene(pos, vel).features[1, :, :5])
    batch = s.to_batch()
    assert batch.kinematics.dtype.is_floating_point and batch.size == 2
