"""TorchScript export with a manifest, and the one loader that evaluation and the service use.

Layout of an exported model directory ``models/NAME/``:
    model.ts       ``torch.jit.script`` of the model: forward on the raw tensors of a Batch
                   (kinematics, safety, behaviour, agent_mask, history_mask) or, for the
                   scene-centric model, of a SceneBatch (``SCENE_INPUT_FIELDS``) ->
                   PredictionTensors
    manifest.json  what the model expects and what it is (see :func:`build_manifest`)

Everything is scripted (no tracing): every module, including the LSTMs and GRUs, compiles
with ``torch.jit.script``, which keeps the data-dependent masking and the ablation branches.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import torch
from torch import nn

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS
from citf_core.features.config import FEATURE_SCHEMA_VERSION, FeatureConfig
from citf_core.io import atomic_path
from citf_core.model.inputs import WINDOW_INPUT_FIELDS, wants_scene
from citf_core.model.integrity import (
    MODEL_HASH_KEY,
    ONNX_HASH_KEY,
    OUTPUT_SIGNATURE_KEY,
    PROGRAM_HASH_KEY,
    file_sha256,
    output_signature,
)
from citf_core.model.params import count_parameters
from citf_core.model.prediction import MODE_NAMES, SINGLE_MODE_NAMES
from citf_core.model.registry import model_config, model_kind, model_normalization
from citf_core.scene import SCENE_INPUT_FIELDS

MANIFEST_FORMAT_VERSION = 1
MODEL_FILE = "model.ts"
MANIFEST_FILE = "manifest.json"
# torch 2.13 deprecates TorchScript; it is still the format the service loads (no Python
# model code needed at run time), so the warning is expected here and silenced narrowly.
JIT_DEPRECATION = r"`torch\.jit\.(script|load)` is deprecated"


def build_manifest(
    model: nn.Module,
    training_summary: dict[str, Any] | None = None,
    metrics: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON-able description of ``model`` that goes next to ``model.ts``."""
    config = model_config(model)
    stats = model_normalization(model)
    n_modes = config.n_modes
    return {
        "format_version": MANIFEST_FORMAT_VERSION,
        "model_kind": model_kind(model),
        # what a caller builds for it, and the order of forward's arguments
        "input_form": input_form(model),
        "input_signature": list(input_signature(model)),
        # the shapes of its outputs ("B" targets); the loader checks them on a forward pass
        OUTPUT_SIGNATURE_KEY: output_signature(n_modes, config.future_steps),
        "model_config": config.to_dict(),
        "parameter_count": count_parameters(model),
        "feature_schema_version": FEATURE_SCHEMA_VERSION,
        # the features of the training samples (what the service must compute)
        "feature_config": FeatureConfig.from_record(
            (training_summary or {}).get("features")
        ).to_dict(),
        "dt_s": config.dt_s,
        "history_steps": config.history_steps,
        "future_steps": config.future_steps,
        "n_modes": n_modes,
        "mode_names": list(MODE_NAMES if n_modes == len(MODE_NAMES) else SINGLE_MODE_NAMES),
        "lateral_maneuvers": list(LATERAL_MANEUVERS),
        "longitudinal_maneuvers": list(LONGITUDINAL_MANEUVERS),
        "normalization": None if stats is None else stats.to_dict(),
        # The window sampler the model was trained with (the service and evaluation cut
        # their inputs with it); the defaults for a model trained on default samples.
        "sampler_config": sampler_config(config, training_summary),
        # the least history its training targets had, so the least a served target needs
        # (null: the full history)
        "min_history_s": (training_summary or {}).get("short_history_s"),
        "training_summary": training_summary,
        "metrics": metrics,
        "torch_version": torch.__version__,
    }


def input_form(model: nn.Module) -> str:
    """ "scene" for a model that reads a SceneBatch, else "windows" (a Batch)."""
    return "scene" if wants_scene(model) else "windows"


def input_signature(model: nn.Module) -> tuple[str, ...]:
    """The tensors ``model.forward`` takes, in order."""
    return SCENE_INPUT_FIELDS if wants_scene(model) else WINDOW_INPUT_FIELDS


def sampler_config(config: Any, training_summary: dict[str, Any] | None) -> dict[str, Any]:
    """The sampler configuration of the training data, checked against the model's grid."""
    from citf_core.sampling import SamplerConfig

    recorded = (training_summary or {}).get("sampler")
    grid = (config.dt_s, config.history_steps, config.future_steps)
    return SamplerConfig.for_model(recorded, *grid).to_dict()


def script_model(model: nn.Module) -> torch.jit.ScriptModule:
    """``torch.jit.script`` of an eval-mode copy's graph (the model itself is not changed)."""
    was_training = model.training
    model.eval()
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=JIT_DEPRECATION, category=DeprecationWarning)
            return torch.jit.script(model)
    finally:
        model.train(was_training)


def export_model(
    model: nn.Module,
    out_dir: str | Path,
    training_summary: dict[str, Any] | None = None,
    metrics: dict[str, Any] | None = None,
    program: bool = False,
    onnx: bool = False,
) -> Path:
    """Write ``out_dir/model.ts`` and ``out_dir/manifest.json`` (with ``program`` also
    ``model.pt2``, see :mod:`citf_core.model.program`; with ``onnx`` also ``model.onnx``,
    see :mod:`citf_core.model.onnx_program`); returns ``out_dir``."""
    from citf_core.model.onnx_program import ONNX_FILE, export_onnx
    from citf_core.model.program import PROGRAM_FILE, export_program

    if onnx and not wants_scene(model):
        raise ValueError("ONNX export is for the scene-centric model (kind citf-scene) only")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = build_manifest(model, training_summary, metrics)
    # every file is written beside, then moved in: a failed export leaves out_dir as it was
    with tempfile.TemporaryDirectory(dir=out, prefix=".export-") as staging:
        stage = Path(staging)
        script_model(model).save(str(stage / MODEL_FILE))
        k = int(manifest["sampler_config"]["max_neighbors"])
        if program:
            export_program(model, stage, k)
            manifest["program_file"] = PROGRAM_FILE
        if onnx:
            export_onnx(model, stage, k)
            manifest["onnx_file"] = ONNX_FILE
        for file in stage.iterdir():
            os.replace(file, out / file.name)
    for name, written in ((PROGRAM_FILE, program), (ONNX_FILE, onnx)):
        if not written:  # a form of an earlier export would not be this model
            (out / name).unlink(missing_ok=True)
    _write_manifest(out, manifest)
    return out


def refresh_manifest(out_dir: str | Path) -> Path:
    """Rewrite ``out_dir/manifest.json`` in today's format for the model files beside it,
    which are not touched: the model is rebuilt from the old manifest (kind, config,
    statistics; config fields added since take their defaults) with ``model.ts``'s
    weights and must reproduce its outputs; training summary, metrics and the torch
    version that wrote the file are kept. A manifest recording another file's hash is
    refused."""
    from citf_core.model.integrity import check_same_outputs, rebuild_from_manifest, run_probe
    from citf_core.model.loader import load_script, manifest_probe, read_manifest

    out = Path(out_dir)
    if not (out / MODEL_FILE).is_file():
        raise ValueError(f"{out}: no {MODEL_FILE} to describe")
    old = read_manifest(out)
    recorded = old.get(MODEL_HASH_KEY)
    if recorded is not None and recorded != file_sha256(out / MODEL_FILE):
        raise ValueError(f"{out / MANIFEST_FILE} describes another {MODEL_FILE}; export it again")
    module = load_script(out / MODEL_FILE)
    model = rebuild_from_manifest(old, module, fill_defaults=True)
    probe = manifest_probe(old, wants_scene(module))
    check_same_outputs(run_probe(module, probe), run_probe(model, probe))
    manifest = build_manifest(model, old.get("training_summary"), old.get("metrics"))
    manifest["torch_version"] = old.get("torch_version", manifest["torch_version"])
    for key in ("program_file", "onnx_file"):
        if key in old:
            manifest[key] = old[key]
    _write_manifest(out, manifest)
    return out


def _write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    """Record the hashes of the model files, then write the manifest: last, so that a
    directory with a manifest always has the model it describes."""
    from citf_core.model.onnx_program import ONNX_FILE
    from citf_core.model.program import PROGRAM_FILE

    manifest[MODEL_HASH_KEY] = file_sha256(out / MODEL_FILE)
    if manifest.get("program_file") == PROGRAM_FILE:
        manifest[PROGRAM_HASH_KEY] = file_sha256(out / PROGRAM_FILE)
    if manifest.get("onnx_file") == ONNX_FILE:
        manifest[ONNX_HASH_KEY] = file_sha256(out / ONNX_FILE)
    with atomic_path(out / MANIFEST_FILE) as partial:
        partial.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
