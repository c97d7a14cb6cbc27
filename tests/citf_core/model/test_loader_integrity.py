"""The loader refuses a model file that is not the one its manifest describes: another
file (its hash), a forged hash (the recorded kind and config), edited modes or grid (one
forward pass on a synthetic input); the version follows the file and the manifest."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
import torch

from citf_core.model import CITFConfig, build_model, export_model, load_exported
from citf_core.model.export import refresh_manifest
from citf_core.model.integrity import file_sha256, output_signature

SHIPPED = Path(__file__).parents[3] / "models" / "citf-default"


def _manifest(path: Path) -> dict:
    return json.loads((path / "manifest.json").read_text())


def _write(path: Path, manifest: dict) -> None:
    (path / "manifest.json").write_text(json.dumps(manifest))


def _export(tmp_path: Path, kind: str, name: str | None = None, **config: Any) -> Path:
    torch.manual_seed(0)
    base = CITFConfig(**config).to_dict() if kind in ("citf", "citf-scene") else None
    return export_model(build_model(kind, base).eval(), tmp_path / (name or kind))


def _swap_model(src: Path, dst: Path) -> None:
    shutil.copyfile(src / "model.ts", dst / "model.ts")


@pytest.mark.parametrize("other", ["lstm", "cv"])
def test_another_models_file_beside_a_manifest_is_refused(tmp_path: Path, other: str) -> None:
    citf, foreign = _export(tmp_path, "citf"), _export(tmp_path, other)
    _swap_model(foreign, citf)  # was served under citf's name, metrics and modes
    with pytest.raises(ValueError, match="is not the model its manifest describes"):
        load_exported(citf)


@pytest.mark.parametrize("other", ["lstm", "cv"])
def test_another_file_beside_the_shipped_manifest_is_refused(tmp_path: Path, other: str) -> None:
    shipped = tmp_path / "citf-default"
    shutil.copytree(SHIPPED, shipped)
    _swap_model(_export(tmp_path, other), shipped)
    with pytest.raises(ValueError, match="is not the model its manifest describes"):
        load_exported(shipped)


@pytest.mark.parametrize(
    ("kind", "other", "message"),
    [
        ("citf", "lstm", "is a LSTMBaseline, its manifest says model_kind 'citf'"),
        ("ca", "cv", "is a ConstantVelocity, its manifest says model_kind 'ca'"),
    ],
)
def test_a_forged_hash_does_not_make_another_model_pass(
    tmp_path: Path, kind: str, other: str, message: str
) -> None:
    out, foreign = _export(tmp_path, kind), _export(tmp_path, other)
    _swap_model(foreign, out)
    _write(out, dict(_manifest(out), model_sha256=file_sha256(out / "model.ts")))
    with pytest.raises(ValueError, match=message):
        load_exported(out)


def test_weights_of_another_size_are_refused(tmp_path: Path) -> None:
    out, bigger = _export(tmp_path, "citf"), _export(tmp_path, "citf", "big", decoder_dim=64)
    _swap_model(bigger, out)
    _write(out, dict(_manifest(out), model_sha256=file_sha256(out / "model.ts")))
    with pytest.raises(ValueError, match="is not the model_kind 'citf' of the config"):
        load_exported(out)


def test_an_edited_model_config_is_refused(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf")
    manifest = _manifest(out)
    manifest["model_config"]["mu_scale_m"] = 3.0  # same weights, other outputs
    _write(out, manifest)
    with pytest.raises(ValueError, match="mu_m differs from that of the model its manifest"):
        load_exported(out)


def test_a_manifest_edited_to_six_modes_is_refused_at_load(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf-scene")
    names = [f"mode{i}" for i in range(6)]
    edited = dict(_manifest(out), n_modes=6, mode_names=names)
    _write(out, edited)  # gave /readyz 200 and a 500 per request before
    with pytest.raises(ValueError, match=r"output_signature .* is not the one of n_modes = 6"):
        load_exported(out)
    _write(out, dict(edited, output_signature=output_signature(6, 25)))
    shapes = r"mu_m is \(2, 9, 25, 2\) .* manifest says \(2, 6, 25, 2\)"
    with pytest.raises(ValueError, match=shapes):
        load_exported(out)


def test_a_manifest_edited_to_twenty_history_steps_is_refused(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf-scene")
    manifest = _manifest(out)
    manifest["history_steps"] = manifest["sampler_config"]["history_steps"] = 20
    _write(out, manifest)  # failed in the service's warm-up with a traceback before
    with pytest.raises(ValueError, match="history_steps = 20 is not its model_config's 16"):
        load_exported(out)


def test_a_manifest_without_hash_or_signature_is_refused(tmp_path: Path) -> None:
    out = _export(tmp_path, "cv")
    manifest = _manifest(out)
    del manifest["model_sha256"]
    _write(out, manifest)
    with pytest.raises(ValueError, match=r"lacks model_sha256.*--refresh-manifest"):
        load_exported(out)
    del manifest["output_signature"]
    _write(out, manifest)
    with pytest.raises(ValueError, match="lacks output_signature"):
        load_exported(out)


def test_the_version_hashes_the_model_file_and_the_manifest(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf-scene")
    before = load_exported(out).version
    assert load_exported(out).version == before and len(before) == 12
    manifest = _manifest(out)
    manifest["sampler_config"]["max_neighbors"] = 4  # other predictions, same model file
    _write(out, manifest)
    assert load_exported(out).version != before


def test_refresh_rewrites_an_old_manifest_and_keeps_the_model(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf")
    written = _manifest(out)
    old = {k: v for k, v in written.items() if k not in ("model_sha256", "output_signature")}
    _write(out, old)
    model_bytes = (out / "model.ts").read_bytes()
    refresh_manifest(out)
    assert _manifest(out) == written and (out / "model.ts").read_bytes() == model_bytes
    assert load_exported(out).manifest == written


def test_refresh_refuses_a_model_its_manifest_does_not_describe(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf")
    _swap_model(_export(tmp_path, "lstm"), out)
    with pytest.raises(ValueError, match=r"describes another model\.ts"):
        refresh_manifest(out)
    manifest = _manifest(out)
    del manifest["model_sha256"]
    _write(out, manifest)
    with pytest.raises(ValueError, match="is a LSTMBaseline"):
        refresh_manifest(out)


def test_the_shipped_manifest_is_what_refresh_writes(tmp_path: Path) -> None:
    shipped = tmp_path / "citf-default"
    shutil.copytree(SHIPPED, shipped)
    refresh_manifest(shipped)
    assert _manifest(shipped) == _manifest(SHIPPED)
    assert load_exported(SHIPPED).manifest["model_sha256"] == file_sha256(SHIPPED / "model.ts")


def test_a_config_field_added_since_export_is_filled_by_refresh_only(tmp_path: Path) -> None:
    out = _export(tmp_path, "citf")
    written = _manifest(out)
    manifest = copy.deepcopy(written)
    del manifest["model_config"]["velocity_prior"]  # as if the field came after the export
    _write(out, manifest)
    with pytest.raises(ValueError, match=r"lacks \['velocity_prior'\] .*--refresh-manifest"):
        load_exported(out)
    refresh_manifest(out)  # its default reproduces the file's outputs
    assert _manifest(out) == written


def test_the_program_file_is_checked_against_its_hash(tmp_path: Path) -> None:
    out = export_model(build_model("cv"), tmp_path / "cv", program=True)
    assert _manifest(out)["program_sha256"] == file_sha256(out / "model.pt2")
    assert load_exported(out, runtime="export").manifest["model_kind"] == "cv"
    other = export_model(build_model("ca"), tmp_path / "ca", program=True)
    shutil.copyfile(other / "model.pt2", out / "model.pt2")
    with pytest.raises(ValueError, match=r"model\.pt2 is not the model its manifest describes"):
        load_exported(out, runtime="export")
