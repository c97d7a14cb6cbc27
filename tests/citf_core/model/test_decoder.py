"""The decoder's mode probabilities: the maneuvers' product, or a mode head's own."""

from __future__ import annotations

from pathlib import Path

import torch

from citf_core.model import export_model, load_exported
from citf_core.model.config import CITFConfig
from citf_core.model.inputs import predict
from citf_core.model.integrity import OUTPUT_FIELDS
from citf_core.model.registry import build_model
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from tests.citf_core.model.test_scene_citf import TARGETS, highway


def _product(lateral: torch.Tensor, longitudinal: torch.Tensor) -> torch.Tensor:
    return (lateral[:, :, None] * longitudinal[:, None]).reshape(-1, 9)


def test_without_a_mode_head_the_modes_are_the_maneuvers_product() -> None:
    torch.manual_seed(0)
    model = build_model("citf-scene").eval()
    assert model.decoder.modes is None
    with torch.no_grad():
        out = predict(model, build_scene(highway(), TARGETS, SamplerConfig()).to_batch())
    torch.testing.assert_close(out.mode_prob, _product(out.lateral_prob, out.longitudinal_prob))


def test_a_mode_head_exports_to_both_runtimes_with_the_eager_numbers(tmp_path: Path) -> None:
    torch.manual_seed(0)
    config = CITFConfig.ablation("C", mode_head=True).to_dict()
    model = build_model("citf-scene", config).eval()
    batch = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    with torch.no_grad():
        eager = predict(model, batch)
    assert torch.allclose(eager.mode_prob.sum(dim=1), torch.ones(len(TARGETS)))
    assert not torch.allclose(
        eager.mode_prob, _product(eager.lateral_prob, eager.longitudinal_prob), atol=1e-3
    )
    out = export_model(model, tmp_path / "m", onnx=True)
    for runtime in ("torchscript", "onnx"):
        loaded = load_exported(out, runtime=runtime)
        assert loaded.manifest["model_config"]["mode_head"]
        got = loaded.predict(batch)
        for name in OUTPUT_FIELDS:
            torch.testing.assert_close(
                getattr(got, name), getattr(eager, name), rtol=1e-4, atol=1e-4
            )


def test_a_model_without_maneuver_heads_has_no_mode_head() -> None:
    model = build_model("citf-scene", CITFConfig.ablation("E", mode_head=True).to_dict())
    assert model.decoder.modes is None
