"""The maneuver heads' view of the neighbours (``maneuver_neighbors``)."""

from __future__ import annotations

import pytest
import torch

from citf_core.model.config import CITFConfig
from citf_core.model.export import script_model
from citf_core.model.inputs import predict, step_validity
from citf_core.model.maneuver_context import NeighbourContext, window_pairs
from citf_core.model.registry import build_model
from citf_core.model.scene_frames import pair_kinematics, target_slots
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from citf_core.sampling.window import build_samples
from tests.citf_core.model.test_scene_citf import TARGETS, highway


def _pairs(b: int = 5, k: int = 4, h: int = 16) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    defined = torch.rand(b, k, h, generator=g) > 0.2
    pair = torch.randn(b, k, h, 6, generator=g) * defined[..., None]
    return pair, defined


def test_the_summary_ignores_slot_order_and_unobserved_neighbours() -> None:
    torch.manual_seed(0)
    context = NeighbourContext(16).eval()
    pair, defined = _pairs()
    out = context(pair, defined)
    order = torch.tensor([2, 0, 3, 1])
    torch.testing.assert_close(context(pair[:, order], defined[:, order]), out)
    # a padded slot (never observed) changes nothing, whatever its values
    extra = torch.randn(5, 1, 16, 6) * 100
    unseen = torch.zeros(5, 1, 16, dtype=torch.bool)
    padded = context(torch.cat([pair, extra], 1), torch.cat([defined, unseen], 1))
    torch.testing.assert_close(padded, out)
    assert torch.equal(context(pair[:, :0], defined[:, :0]), torch.zeros(5, 16))
    # what it reads: now and 1 s before; other steps do not enter
    moved = pair.clone()
    moved[:, :, 3] += 50.0
    torch.testing.assert_close(context(moved, defined), out)
    moved[:, :, -1] += 50.0
    assert not torch.allclose(context(moved, defined), out)


def test_both_forms_read_the_same_neighbours() -> None:
    scene = highway()
    w = build_samples(scene, TARGETS, SamplerConfig()).to_batch()
    s = build_scene(scene, TARGETS, SamplerConfig()).to_batch()
    rows, ok = target_slots(s.targets, s.neighbors)
    scene_pair, scene_ok = pair_kinematics(
        s.kinematics, s.vehicle_heading_rad, s.history_mask, rows, ok, True
    )
    valid = step_validity(w.agent_mask, w.history_mask)
    window_pair, window_ok = window_pairs(w.kinematics * valid[..., None], valid)
    assert torch.equal(scene_ok[:, 1:], window_ok)
    torch.testing.assert_close(scene_pair[:, 1:], window_pair, atol=2e-5, rtol=0)


@pytest.mark.parametrize("ablation", ["F", "C", "D"])
def test_models_with_it_script_and_give_the_eager_numbers(ablation: str) -> None:
    torch.manual_seed(0)
    config = CITFConfig.ablation(ablation, maneuver_neighbors=True).to_dict()
    scene = highway()
    for kind, batch in (
        ("citf-scene", build_scene(scene, TARGETS, SamplerConfig()).to_batch()),
        ("citf", build_samples(scene, TARGETS, SamplerConfig()).to_batch()),
    ):
        model = build_model(kind, config).eval()
        assert model.decoder.neighbours is not None
        with torch.no_grad():
            eager, scripted = predict(model, batch), predict(script_model(model), batch)
        torch.testing.assert_close(scripted.longitudinal_prob, eager.longitudinal_prob)
        torch.testing.assert_close(scripted.mu_m, eager.mu_m)
    assert build_model("citf-scene").decoder.neighbours is None  # off by default


def test_a_model_without_maneuver_heads_reads_no_neighbours() -> None:
    config = CITFConfig.ablation("E", maneuver_neighbors=True)
    assert not config.heads_read_neighbours
    for kind in ("citf-scene", "citf"):
        model = build_model(kind, config.to_dict()).eval()
        assert model.decoder.neighbours is None and not model.heads_read_neighbours
        script_model(model)
