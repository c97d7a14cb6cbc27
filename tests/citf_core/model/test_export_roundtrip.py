"""Export to model.ts + manifest.json, the loader's refusals, and checkpoint round trips."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from citf_core.features.config import FEATURE_SCHEMA_VERSION, FeatureConfig
from citf_core.model import (
    CITF,
    CITFConfig,
    Normalization,
    build_model,
    count_parameters,
    export_model,
    load_checkpoint,
    load_exported,
    predict,
    save_checkpoint,
)
from citf_core.sampling import SamplerConfig

KINDS = ["citf", "lstm", "cv", "ca"]


def _close(a, b, tol: float = 1e-5) -> bool:
    return all(
        float((getattr(a, n) - getattr(b, n)).abs().max()) < tol
        for n in ("mu_m", "sigma_m", "rho", "mode_prob", "lateral_prob", "longitudinal_prob")
    )


@pytest.mark.parametrize("kind", KINDS)
def test_export_and_load_reproduce_outputs(kind: str, tmp_path: Path, make_batch) -> None:
    torch.manual_seed(0)
    model = build_model(kind).eval()
    out = export_model(
        model, tmp_path / "m", training_summary={"samples": 10}, metrics={"ade_m": 1.0}
    )
    loaded = load_exported(out)
    batch = make_batch(batch=3, agents=4)
    with torch.no_grad():
        assert _close(predict(model, batch), loaded.predict(batch))
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["model_kind"] == kind
    assert manifest["feature_schema_version"] == FEATURE_SCHEMA_VERSION
    assert manifest["feature_config"] == FeatureConfig().to_dict()
    assert (
        manifest["dt_s"] == 0.2
        and manifest["history_steps"] == 16
        and manifest["future_steps"] == 25
    )
    assert manifest["parameter_count"] == count_parameters(model)
    assert len(manifest["mode_names"]) == manifest["n_modes"] == loaded.predict(batch).n_modes
    assert manifest["metrics"] == {"ade_m": 1.0}


def test_manifest_carries_normalisation(tmp_path: Path) -> None:
    stats = Normalization(kinematics_mean=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
    out = export_model(CITF(CITFConfig(), stats), tmp_path / "m")
    manifest = load_exported(out).manifest
    assert Normalization.from_dict(manifest["normalization"]) == stats


def _exported(tmp_path: Path) -> Path:
    return export_model(build_model("cv"), tmp_path / "m")


def _edit_manifest(path: Path, **changes: object) -> None:
    manifest = json.loads((path / "manifest.json").read_text())
    manifest.update(changes)
    (path / "manifest.json").write_text(json.dumps(manifest))


def test_loader_refuses_other_schema_version(tmp_path: Path) -> None:
    out = _exported(tmp_path)
    _edit_manifest(out, feature_schema_version=FEATURE_SCHEMA_VERSION + 1)
    with pytest.raises(ValueError, match="feature schema version"):
        load_exported(out)


def test_loader_refuses_other_feature_config(tmp_path: Path) -> None:
    out = _exported(tmp_path)
    _edit_manifest(out, feature_config=FeatureConfig(graph_radius_m=30.0).to_dict())
    with pytest.raises(ValueError, match="graph_radius_m"):
        load_exported(out, FeatureConfig())
    assert load_exported(out, FeatureConfig(graph_radius_m=30.0)).manifest["model_kind"] == "cv"
    assert load_exported(out).features == FeatureConfig(graph_radius_m=30.0)


def test_loader_refuses_invalid_feature_config(tmp_path: Path) -> None:
    out = _exported(tmp_path)
    _edit_manifest(out, feature_config={"schema_version": 1, "radius": 3.0})
    with pytest.raises(ValueError, match="feature_config is not valid"):
        load_exported(out)


@pytest.mark.parametrize(
    ("sampler", "message"),
    [
        ({"history_steps": 10}, r"\(0\.2, 10, 25\) is not the model's \(0\.2, 16, 25\)"),
        ({"dt_s": 0.1}, "is not the model's"),
        ({"bogus": 1}, r"sampler configuration is not valid: .*bogus"),
        ({"max_neighbors": "eight"}, "sampler configuration is not valid"),
        ({"max_neighbors": -1}, "max_neighbors must be a positive"),
        ([1, 2], "must be an object"),
    ],
)
def test_loader_refuses_an_invalid_or_off_grid_sampler_config(
    tmp_path: Path, sampler: object, message: str
) -> None:
    out = _exported(tmp_path)
    manifest = json.loads((out / "manifest.json").read_text())
    recorded = dict(manifest["sampler_config"], **sampler) if isinstance(sampler, dict) else sampler
    _edit_manifest(out, sampler_config=recorded)
    with pytest.raises(ValueError, match="manifest sampler configuration") as refused:
        load_exported(out)
    assert refused.match(message)


def test_the_least_target_history_is_the_training_windows(tmp_path: Path) -> None:
    out = export_model(build_model("cv"), tmp_path / "m", training_summary={"short_history_s": 1.0})
    assert json.loads((out / "manifest.json").read_text())["min_history_s"] == 1.0
    assert load_exported(out).min_history_steps == 6
    assert load_exported(_exported(tmp_path / "full")).min_history_steps == 16  # null


@pytest.mark.parametrize("value", [True, "1 s", 0.0, 3.2, float("nan")])
def test_loader_refuses_a_least_history_the_window_cannot_hold(
    tmp_path: Path, value: object
) -> None:
    out = _exported(tmp_path)
    _edit_manifest(out, min_history_s=value)
    with pytest.raises(ValueError, match="manifest min_history_s must be"):
        load_exported(out)


def test_loader_refuses_a_grid_that_is_not_numbers(tmp_path: Path) -> None:
    out = _exported(tmp_path)
    _edit_manifest(out, history_steps="sixteen")
    with pytest.raises(ValueError, match="must be numbers"):
        load_exported(out)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"n_modes": 2}, "must list n_modes = 2 names"),  # the cv model names its 1 mode
        ({"mode_names": [7]}, "must be strings"),
        ({"mode_names": "most likely"}, "must list n_modes = 1 names"),
        ({"n_modes": 0, "mode_names": []}, "positive integer"),
        ({"n_modes": "1"}, "positive integer"),
    ],
)
def test_loader_refuses_modes_the_manifest_does_not_name(
    tmp_path: Path, changes: dict[str, object], message: str
) -> None:
    out = _exported(tmp_path)
    _edit_manifest(out, **changes)
    with pytest.raises(ValueError, match=message):
        load_exported(out)


def test_export_refuses_training_samples_on_another_grid(tmp_path: Path) -> None:
    summary = {"sampler": SamplerConfig(history_steps=10).to_dict()}
    with pytest.raises(ValueError, match="is not the model's"):
        export_model(build_model("cv"), tmp_path / "m", training_summary=summary)


def test_export_records_the_training_samples_features(tmp_path: Path) -> None:
    summary = {"features": FeatureConfig(ttc_max_s=8.0).to_dict()}
    out = export_model(build_model("cv"), tmp_path / "m", training_summary=summary)
    assert load_exported(out).features == FeatureConfig(ttc_max_s=8.0)


def _garbage_with_its_hash(path: Path) -> None:
    from citf_core.model.integrity import file_sha256

    (path / "model.ts").write_bytes(b"not a zip")
    _edit_manifest(path, model_sha256=file_sha256(path / "model.ts"))


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda p: (p / "model.ts").write_bytes(b"not a zip"), "is not the model its manifest"),
        (_garbage_with_its_hash, "cannot load TorchScript"),
        (lambda p: (p / "model.ts").unlink(), "no model.ts"),
        (lambda p: (p / "manifest.json").write_text("{truncated"), "corrupt manifest"),
        (lambda p: (p / "manifest.json").unlink(), "no manifest.json"),
        (lambda p: (p / "manifest.json").write_text('{"format_version": 1}'), "manifest lacks"),
    ],
)
def test_loader_refuses_damaged_directories(tmp_path: Path, damage, message: str) -> None:
    out = _exported(tmp_path)
    damage(out)
    with pytest.raises(ValueError, match=message):
        load_exported(out)


def test_loader_refuses_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not found"):
        load_exported(tmp_path / "nope")


@pytest.mark.parametrize("kind", KINDS)
def test_checkpoint_round_trip(kind: str, tmp_path: Path, make_batch) -> None:
    torch.manual_seed(1)
    model = build_model(kind).eval()
    path = save_checkpoint(
        tmp_path / "c.pt", model, training_summary={"epochs": 2}, metrics={"nll": 3.0}
    )
    ckpt = load_checkpoint(path)
    assert (
        ckpt.kind == kind
        and ckpt.training_summary == {"epochs": 2}
        and ckpt.metrics == {"nll": 3.0}
    )
    batch = make_batch(batch=2, agents=3)
    with torch.no_grad():
        assert _close(predict(model, batch), predict(ckpt.model, batch), tol=0.0 + 1e-7)


def test_checkpoint_rebuilds_ablation_and_statistics(tmp_path: Path) -> None:
    stats = Normalization(safety_std=(2.0, 2.0, 2.0, 2.0, 2.0))
    model = CITF(CITFConfig.ablation("A", decoder_dim=64), stats)
    ckpt = load_checkpoint(save_checkpoint(tmp_path / "c.pt", model))
    assert ckpt.model.config == model.config
    assert ckpt.model.normalizer.stats() == stats


@pytest.mark.parametrize("content", [b"garbage", None])
def test_bad_checkpoint_is_refused(tmp_path: Path, content: bytes | None) -> None:
    path = tmp_path / "c.pt"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ValueError, match="checkpoint"):
        load_checkpoint(path)


def test_checkpoint_with_mismatched_weights_is_refused(tmp_path: Path) -> None:
    path = save_checkpoint(tmp_path / "c.pt", CITF(CITFConfig()))
    payload = torch.load(path, weights_only=True)
    payload["model_config"]["decoder_dim"] = 64
    torch.save(payload, path)
    with pytest.raises(ValueError, match="does not match"):
        load_checkpoint(path)


@pytest.mark.parametrize("field", ["mu_scale_m", "agent_history", "maneuver_history"])
def test_a_checkpoint_from_before_a_config_field_is_refused(field: str, tmp_path: Path) -> None:
    path = save_checkpoint(tmp_path / "c.pt", CITF(CITFConfig()))
    payload = torch.load(path, weights_only=True)
    del payload["model_config"][field]
    torch.save(payload, path)
    with pytest.raises(ValueError, match=f"lacks \\['{field}'\\]"):
        load_checkpoint(path)


def test_the_loader_refuses_a_model_of_another_input_form(tmp_path: Path) -> None:
    torch.manual_seed(0)
    out = export_model(build_model("citf-scene").eval(), tmp_path / "scene")
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["input_form"] == "scene"
    assert manifest["input_signature"][-2:] == ["neighbors", "targets"]
    assert load_exported(out).scene
    manifest["input_form"] = "windows"
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="reads scene but its manifest says input_form 'windows'"):
        load_exported(out)
    manifest["input_form"] = "graph"
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="input_form must be 'windows' or 'scene'"):
        load_exported(out)


@pytest.mark.parametrize("kind", ["citf-scene", "citf"])
def test_the_exported_program_predicts_what_torchscript_does(kind: str, tmp_path: Path) -> None:
    from citf_core.sampling.scene import build_scene
    from citf_core.sampling.window import build_samples
    from tests.citf_core.model.test_scene_citf import TARGETS, highway

    torch.manual_seed(0)
    out = export_model(build_model(kind).eval(), tmp_path / kind, program=True)
    assert json.loads((out / "manifest.json").read_text())["program_file"] == "model.pt2"
    scripted, program = load_exported(out), load_exported(out, runtime="export")
    build = build_scene if kind == "citf-scene" else build_samples
    for targets in (TARGETS, TARGETS[:1]):  # the program's batch size is dynamic
        batch = build(highway(), targets, SamplerConfig()).to_batch()
        assert _close(scripted.predict(batch), program.predict(batch))
    if kind == "citf-scene":
        bad = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
        bad.neighbors[0, 0] = bad.vehicles
        with pytest.raises(ValueError, match="outside"):
            program.predict(bad)


def test_a_program_is_loaded_only_where_it_was_exported(tmp_path: Path) -> None:
    out = export_model(build_model("cv"), tmp_path / "cv")
    with pytest.raises(ValueError, match=r"no model\.pt2"):
        load_exported(out, runtime="export")
    with pytest.raises(ValueError, match="runtime must be"):
        load_exported(out, runtime="tflite")


def test_a_record_from_an_older_config_is_refused_not_guessed() -> None:
    from citf_core.model import rebuild_model

    config = CITFConfig().to_dict()
    del config["velocity_prior"]  # a field added after the record was written
    with pytest.raises(ValueError, match=r"lacks \['velocity_prior'\]: written by an older"):
        rebuild_model("citf", config, None)


def test_a_checkpoint_from_before_an_added_field_is_the_model_of_before(tmp_path: Path) -> None:
    from citf_core.model.config import ADDED_CITF_FIELDS

    torch.manual_seed(0)
    model = build_model("citf-scene").eval()
    path = save_checkpoint(tmp_path / "c.pt", model)
    payload = torch.load(path, weights_only=True)
    for field in ADDED_CITF_FIELDS:
        del payload["model_config"][field]
    torch.save(payload, path)
    loaded = load_checkpoint(path).model
    assert loaded.config == model.config  # the added fields' values build that model
    for a, b in zip(loaded.state_dict().values(), model.state_dict().values(), strict=True):
        assert torch.equal(a, b)
