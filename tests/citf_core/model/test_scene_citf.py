"""The scene-centric CITF: frames equal to the windows', invariances, batching, refusals."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from citf_core.model.export import script_model
from citf_core.model.inputs import predict
from citf_core.model.registry import build_model
from citf_core.model.scene_frames import own_frame, pair_kinematics, pair_steps, target_slots
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from citf_core.sampling.window import SceneHistory, build_samples
from citf_core.scene import concat_scenes


def highway(v: int = 12, seed: int = 0, offset_m: tuple[float, float] = (4e5, 4e6)) -> SceneHistory:
    """V vehicles in three lanes at 15-30 m/s, far from the world origin; the first two
    seen for only part of the history."""
    rng = np.random.default_rng(seed)
    t = np.arange(16) * 0.2
    x0, lane = rng.uniform(0, 200, v), rng.integers(0, 3, v) * 3.6
    speed, drift = rng.uniform(15, 30, v), rng.normal(0, 0.3, v)
    kin = np.zeros((v, 16, 6))
    kin[:, :, 0] = x0[:, None] + speed[:, None] * t + offset_m[0]
    kin[:, :, 1] = lane[:, None] + drift[:, None] * t + offset_m[1]
    kin[:, :, 2], kin[:, :, 3] = speed[:, None], drift[:, None]
    mask = np.ones((v, 16), bool)
    mask[:2, :7] = False
    feats = rng.random((v, 16, 23)) * 3
    return SceneHistory(np.arange(v), kin, feats, mask, np.full(v, np.nan))


TARGETS = np.arange(2, 12)


@pytest.fixture(scope="module")
def model() -> torch.nn.Module:
    torch.manual_seed(0)
    return build_model("citf-scene").eval()


def test_own_frames_and_pairs_are_those_of_the_windows() -> None:
    scene = highway()
    w = build_samples(scene, TARGETS, SamplerConfig()).to_batch()
    s = build_scene(scene, TARGETS, SamplerConfig()).to_batch()
    own = own_frame(s.kinematics, s.vehicle_heading_rad, s.history_mask)
    torch.testing.assert_close(own[s.targets], w.kinematics[:, 0], atol=2e-5, rtol=0)
    rows, ok = target_slots(s.targets, s.neighbors)
    assert torch.equal(ok, w.agent_mask)
    pair, _ = pair_kinematics(s.kinematics, s.vehicle_heading_rad, s.history_mask, rows, ok, True)
    k, m = w.kinematics, w.history_mask
    expected = (k - k[:, :1]) * (m & m[:, :1])[..., None]
    torch.testing.assert_close(pair, expected, atol=2e-5, rtol=0)
    torch.testing.assert_close(s.origin_xy_m.double(), w.origin_xy_m.double())


def test_absolute_pairs_are_the_windows_slots_in_the_targets_frame() -> None:
    """Model C's pair features: each slot's own (p, v, a) as the window holds it."""
    scene = highway()
    w = build_samples(scene, TARGETS, SamplerConfig()).to_batch()
    s = build_scene(scene, TARGETS, SamplerConfig()).to_batch()
    kin = s.kinematics * s.history_mask[..., None]  # as the model sees it
    rows, ok = target_slots(s.targets, s.neighbors)
    pair, defined = pair_kinematics(kin, s.vehicle_heading_rad, s.history_mask, rows, ok, False)
    assert torch.equal(defined, w.history_mask)
    expected = w.kinematics * w.history_mask[..., None]
    torch.testing.assert_close(pair, expected, atol=2e-5, rtol=0)
    steps = pair_steps(kin, s.vehicle_heading_rad, s.history_mask, rows, False)
    b, n, h = rows.shape[0], rows.shape[1], kin.shape[1]
    observed = defined.reshape(b * n, h).t()
    torch.testing.assert_close(steps[observed], pair.reshape(b * n, h, 6).transpose(0, 1)[observed])


def _rotated(scene: SceneHistory, angle: float, shift: tuple[float, float]) -> SceneHistory:
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    kin = scene.kinematics.copy()
    for i in range(3):
        kin[..., 2 * i : 2 * i + 2] = kin[..., 2 * i : 2 * i + 2] @ rot.T
    kin[..., :2] += shift
    return replace(scene, kinematics=kin)


def test_predictions_do_not_depend_on_where_the_scene_is(model: torch.nn.Module) -> None:
    scene = highway()
    moved = _rotated(scene, 2.1, (-3e5, 1e5))
    with torch.no_grad():
        a = predict(model, build_scene(scene, TARGETS, SamplerConfig()).to_batch())
        b = predict(model, build_scene(moved, TARGETS, SamplerConfig()).to_batch())
    torch.testing.assert_close(a.mu_m, b.mu_m, atol=2e-3, rtol=0)
    torch.testing.assert_close(a.mode_prob, b.mode_prob, atol=1e-4, rtol=0)


def test_vehicle_order_does_not_matter(model: torch.nn.Module) -> None:
    scene = highway()
    perm = np.random.default_rng(1).permutation(12)
    shuffled = SceneHistory(
        *(getattr(scene, f)[perm] for f in ("ids", "kinematics", "features", "mask", "heading_rad"))
    )
    where = np.argsort(perm)  # row of original vehicle i in the shuffled scene
    with torch.no_grad():
        a = predict(model, build_scene(scene, TARGETS, SamplerConfig()).to_batch())
        b = predict(model, build_scene(shuffled, where[TARGETS], SamplerConfig()).to_batch())
    torch.testing.assert_close(a.mu_m, b.mu_m, atol=1e-4, rtol=0)


def test_scenes_side_by_side_predict_as_each_alone(model: torch.nn.Module) -> None:
    one = build_scene(highway(seed=0), TARGETS, SamplerConfig()).to_batch()
    two = build_scene(highway(v=7, seed=3), np.arange(2, 7), SamplerConfig()).to_batch()
    with torch.no_grad():
        both = predict(model, concat_scenes([one, two]))
        alone = [predict(model, one), predict(model, two)]
    # products of another width may round their last bit differently: 1e-6 relative
    torch.testing.assert_close(both.mu_m, torch.cat([p.mu_m for p in alone]), atol=1e-5, rtol=1e-6)


def test_scripted_model_equals_eager(model: torch.nn.Module) -> None:
    batch = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    scripted = script_model(model)
    assert scripted.input_form == "scene"
    with torch.no_grad():
        torch.testing.assert_close(predict(scripted, batch).mu_m, predict(model, batch).mu_m)


INPUTS = (
    "kinematics", "safety", "behaviour", "history_mask", "vehicle_heading_rad", "neighbors",
    "targets",
)  # fmt: skip


@pytest.mark.parametrize(
    ("name", "how", "message"),
    [
        ("neighbors", "out", "outside \\[-1, V\\)"),
        ("targets", "out", "outside \\[0, V\\)"),
        ("targets", "empty", "B >= 1"),
        ("history_mask", "unseen", "not observed at the current step"),
    ],
)
def test_bad_scenes_are_refused_before_the_model_runs(
    model: torch.nn.Module, name: str, how: str, message: str
) -> None:
    batch = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    args = {f: getattr(batch, f) for f in INPUTS}
    value = args[name].clone()
    if how == "out":
        value.view(-1)[0] = batch.vehicles
    elif how == "empty":
        value = value[:0]
    else:
        value[int(batch.targets[0]), -1] = False
    args[name] = value
    for m in (model, script_model(model)):
        with pytest.raises((ValueError, torch.jit.Error), match=message):
            m(*args.values())


def test_a_scene_model_refuses_windows_and_the_paper_model_scenes(model: torch.nn.Module) -> None:
    scene = highway()
    windows = build_samples(scene, TARGETS, SamplerConfig()).to_batch()
    with pytest.raises(ValueError, match="reads a scene, it was given windows"):
        predict(model, windows)
    with pytest.raises(ValueError, match="reads windows, it was given a scene"):
        predict(build_model("citf").eval(), build_scene(scene, TARGETS, SamplerConfig()).to_batch())


@pytest.mark.parametrize("ablation", ["A", "B", "C", "D", "E"])
def test_every_ablation_runs_and_scripts(ablation: str) -> None:
    from citf_core.model.config import CITFConfig

    m = build_model("citf-scene", CITFConfig.ablation(ablation).to_dict()).eval()
    batch = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    with torch.no_grad():
        out = predict(script_model(m), batch)
    assert out.mu_m.shape[0] == TARGETS.size and torch.isfinite(out.mu_m).all()
