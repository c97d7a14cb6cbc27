"""The decoder's mode probabilities (the maneuvers' product, or a mode head's own) and its
F_theta applications (eq. 39's two, or one)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from citf_core.model import export_model, load_exported
from citf_core.model.config import CITFConfig
from citf_core.model.inputs import predict
from citf_core.model.integrity import OUTPUT_FIELDS
from citf_core.model.registry import build_model, fill_added_fields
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


def test_one_decoder_layer_reads_the_first_f_theta_last_output() -> None:
    torch.manual_seed(0)
    model = build_model("citf-scene", CITFConfig.ablation("C", decoder_layers=1).to_dict())
    decoder = model.eval().decoder
    assert decoder.second is None
    o_bar, history = torch.randn(3, 16, model.config.lean_dim), torch.randn(3, 16, 6)
    with torch.no_grad():
        out = decoder(o_bar, history)
        first = decoder.first
        summary = first.mlp(first.norm(first.lstm(o_bar)[0][:, -1:]))[:, 0]
        raw = decoder.head(summary).reshape(3, 9, 25, 5)
    torch.testing.assert_close(out.mu_m, raw[..., 0:2] * decoder.mu_scale_m)
    two = build_model("citf-scene", CITFConfig.ablation("C").to_dict())
    assert two.decoder.second is not None
    assert sum(p.numel() for p in model.parameters()) < sum(p.numel() for p in two.parameters())


def test_one_decoder_layer_exports_to_both_runtimes_with_the_eager_numbers(
    tmp_path: Path,
) -> None:
    torch.manual_seed(0)
    model = build_model("citf-scene", CITFConfig.ablation("C", decoder_layers=1).to_dict())
    batch = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    with torch.no_grad():
        eager = predict(model.eval(), batch)
    out = export_model(model, tmp_path / "m", onnx=True)
    for runtime in ("torchscript", "onnx"):
        loaded = load_exported(out, runtime=runtime)
        assert loaded.manifest["model_config"]["decoder_layers"] == 1
        got = loaded.predict(batch)
        for name in OUTPUT_FIELDS:
            torch.testing.assert_close(
                getattr(got, name), getattr(eager, name), rtol=1e-4, atol=1e-4
            )


def test_a_record_without_decoder_layers_is_the_two_layer_decoder_and_three_is_refused() -> None:
    record = CITFConfig().to_dict()
    del record["decoder_layers"]
    assert fill_added_fields("citf-scene", record)["decoder_layers"] == 2
    with pytest.raises(ValueError, match="decoder_layers must be 1 or 2"):
        CITFConfig(decoder_layers=3)
