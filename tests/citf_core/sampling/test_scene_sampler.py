"""The scene sampler and the scenes in shards: every vehicle once, the windows' neighbours,
and scene batches of any subset of targets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from citf_core.features import FeatureConfig
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.pipeline import SplitRule, write_samples
from citf_core.sampling.scene import build_scene
from citf_core.sampling.shards import SampleTensors, load_all_splits, load_split
from citf_core.sampling.window import SceneHistory, build_samples
from tests.citf_core.model.test_scene_citf import highway
from tests.citf_core.sampling.test_mirror import _scene


def test_the_scene_holds_every_vehicle_once_with_the_windows_neighbours() -> None:
    scene = highway()
    targets = np.arange(2, 12)
    s = build_scene(scene, targets, SamplerConfig())
    w = build_samples(scene, targets, SamplerConfig())
    assert s.kinematics.shape == (12, 16, 6) and s.neighbors.shape == (12, 8)
    np.testing.assert_array_equal(np.where(w.agent_mask[:, 1:], 1, 0), s.neighbors[targets] >= 0)
    np.testing.assert_allclose(s.heading_rad, w.heading_rad)
    np.testing.assert_allclose(s.origin_xy_m, w.origin_xy_m)
    # the scene frame is the world shifted to the vehicles, kept small for float32
    assert np.abs(s.kinematics[..., :2]).max() < 500
    np.testing.assert_allclose(
        s.kinematics[s.history_mask][:, :2] + s.scene_origin_xy_m,
        scene.kinematics[scene.mask][:, :2],
    )
    assert not s.kinematics[~s.history_mask].any()


def test_a_vehicle_seen_briefly_gets_its_heading_from_what_was_seen() -> None:
    scene = highway()
    kin = scene.kinematics.copy()
    kin[0, :, 2:4] = 0.0  # nearly standing: the heading comes from the path
    kin[0, :, 0] = kin[0, 7, 0]
    kin[0, 7:, 1] = kin[0, 7, 1] + np.linspace(0, 3, 9)  # moving along +y while seen
    still = SceneHistory(scene.ids, kin, scene.features, scene.mask, scene.heading_rad)
    s = build_scene(still, np.arange(2, 12), SamplerConfig())
    assert s.vehicle_heading_rad[0] == pytest.approx(np.pi / 2)


def test_a_target_needs_its_whole_history() -> None:
    with pytest.raises(ValueError, match="fully observed history"):
        build_scene(highway(), np.array([0, 5]), SamplerConfig())
    with pytest.raises(ValueError, match="fully observed history"):
        build_samples(highway(), np.array([0, 5]), SamplerConfig())


def test_a_young_target_is_taken_when_partial_and_framed_as_in_the_scene() -> None:
    scene = highway()  # vehicle 0 is seen for the last 9 steps only
    assert not scene.mask[0].all() and scene.mask[0, -1]
    targets = np.array([0, 5])
    s = build_scene(scene, targets, SamplerConfig(), partial=True)
    w = build_samples(scene, targets, SamplerConfig(), partial=True)
    np.testing.assert_allclose(s.heading_rad, w.heading_rad)
    np.testing.assert_array_equal(w.history_mask[0, 0], scene.mask[0])
    assert not w.kinematics[0, 0][~scene.mask[0]].any()
    unseen = SceneHistory(scene.ids, scene.kinematics, scene.features, scene.mask.copy(),
                          scene.heading_rad)  # fmt: skip
    unseen.mask[0, -1] = False
    for build in (build_scene, build_samples):
        with pytest.raises(ValueError, match="observed at the current step"):
            build(unseen, targets, SamplerConfig(), partial=True)


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("samples")
    recs = [(f"rec-{n}", _scene(f"rec-{n}")) for n in (1, 2)]
    write_samples(recs, out, SamplerConfig(), FeatureConfig(), SplitRule(), stride=5)
    return out


def test_scene_batches_of_any_targets_are_their_scenes(written: Path) -> None:
    samples = load_all_splits(written)
    pick = torch.tensor([7, 3, 3 + 1, len(samples) - 1])
    b, w = samples.scene_batch(pick), samples.batch(pick)
    from citf_core.model.scene_frames import own_frame

    own = own_frame(b.kinematics, b.vehicle_heading_rad, b.history_mask)
    torch.testing.assert_close(own[b.targets], w.kinematics[:, 0], atol=2e-5, rtol=0)
    torch.testing.assert_close(b.future_xy_m, w.future_xy_m)
    scenes = samples.tensors["target_scene"][pick].unique().numel()
    assert b.vehicles == int(
        samples.scenes.size[samples.tensors["target_scene"][pick].unique()].sum()
    )
    assert scenes <= 4
    nb = b.neighbors[b.neighbors >= 0]
    assert nb.max() < b.vehicles


def test_splits_keep_their_scenes_when_selected_and_concatenated(written: Path) -> None:
    train, val = load_split(written, "train"), load_split(written, "val")
    both = SampleTensors.concat([train, val])
    assert both.scenes.scenes == train.scenes.scenes + val.scenes.scenes
    last = torch.tensor([len(both) - 1])
    torch.testing.assert_close(
        both.scene_batch(last).kinematics, val.scene_batch(torch.tensor([len(val) - 1])).kinematics
    )
    chosen = both.select(torch.tensor([0, len(both) - 1]))
    torch.testing.assert_close(
        chosen.scene_batch(slice(1, 2)).kinematics, both.scene_batch(last).kinematics
    )


def test_scene_order_keeps_each_scene_together(written: Path) -> None:
    samples = load_all_splits(written)
    order = samples.scene_order(torch.Generator().manual_seed(0))
    assert sorted(order.tolist()) == list(range(len(samples)))
    scene = samples.tensors["target_scene"][order]
    changes = int((scene[1:] != scene[:-1]).sum())
    assert changes == samples.tensors["target_scene"].unique().numel() - 1


def test_a_scene_model_loads_no_windows(written: Path) -> None:
    full, lean = load_split(written, "train"), load_split(written, "train", windows=False)
    assert "kinematics" in full.tensors and "kinematics" not in lean.tensors
    pick = torch.tensor([0, len(lean) - 1])
    torch.testing.assert_close(lean.scene_batch(pick).kinematics, full.scene_batch(pick).kinematics)
    with pytest.raises(ValueError, match="loaded without windows"):
        lean.batch(pick)
    both = SampleTensors.concat([full, lean])
    assert "kinematics" not in both.tensors and len(both) == 2 * len(full)
