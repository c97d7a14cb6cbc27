"""The one loader of exported models (evaluation and the service go through it).

It refuses, with a ValueError naming the problem, a directory without a readable manifest
or model, a manifest whose feature schema version differs from the running code's, and,
when the caller names the feature configuration it will compute, a manifest recording
another one: features computed differently from training would be silently wrong. So is a
sampler configuration that is not valid or not on the model's time grid (windows cut
differently from training). It also refuses a model file that is not the one its manifest
describes (:mod:`citf_core.model.integrity`: the file's hash, the recorded kind, config and
output shapes, checked with one forward pass on a synthetic input).
Callers that compute what the model asks for read :attr:`ExportedModel.features`.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from citf_core.batch import Batch
from citf_core.features.config import FEATURE_SCHEMA_VERSION, FeatureConfig
from citf_core.model.export import (
    JIT_DEPRECATION,
    MANIFEST_FILE,
    MANIFEST_FORMAT_VERSION,
    MODEL_FILE,
)
from citf_core.model.inputs import predict, wants_scene
from citf_core.model.integrity import (
    MODEL_HASH_KEY,
    ONNX_HASH_KEY,
    PROGRAM_HASH_KEY,
    check_file_hash,
    check_grid,
    check_outputs,
    check_same_outputs,
    check_signature,
    model_version,
    probe_input,
    rebuild_from_manifest,
    run_probe,
)
from citf_core.model.prediction import Prediction
from citf_core.scene import SceneBatch

if TYPE_CHECKING:
    from citf_core.sampling.config import SamplerConfig

RUNTIMES = ("torchscript", "export", "onnx")
_REQUIRED = (
    "format_version",
    "model_kind",
    "feature_schema_version",
    "feature_config",
    "history_steps",
    "future_steps",
    "dt_s",
    "n_modes",
    "mode_names",
)


@dataclass(frozen=True)
class ExportedModel:
    """A loaded model and its manifest; ``runtime`` says what runs it (:data:`RUNTIMES`)."""

    module: torch.nn.Module  # ScriptModule, or the wrapper of another runtime
    manifest: dict[str, Any]
    path: Path
    runtime: str = "torchscript"

    @property
    def history_steps(self) -> int:
        """H the model expects."""
        return int(self.manifest["history_steps"])

    @property
    def features(self) -> FeatureConfig:
        """The feature configuration of the training samples (the manifest's)."""
        return FeatureConfig.from_record(self.manifest["feature_config"])

    @property
    def sampler(self) -> SamplerConfig:
        """The sample maker's configuration the model was trained with: the manifest's
        ``sampler_config``; for older manifests the training summary's, else its grid."""
        return manifest_sampler(self.manifest)

    @property
    def min_history_steps(self) -> int:
        """The least history (grid steps, the current one included) a target may have:
        the shortest its training windows had (the full history unless it trained on
        short-history windows)."""
        return manifest_min_history_steps(self.manifest)

    @property
    def version(self) -> str:
        """12 hex digits that change with the model file or any field of its manifest."""
        return model_version(self.manifest)

    @property
    def mode_names(self) -> tuple[str, ...]:
        """Names of the M output modes."""
        return tuple(self.manifest["mode_names"])

    def split_rows(self, parts: int, min_rows: int = 4) -> ExportedModel:
        """The same model running chunks of each batch's targets in ``parts`` parallel
        TorchScript tasks (see :mod:`citf_core.model.parallel`: row chunks of windows, or
        target chunks of a scene, each task encoding all its vehicles). In ONNX Runtime
        (:mod:`citf_core.model.onnx_parallel`): a batch of several scenes as ``parts``
        groups of them on single-thread sessions in parallel, one scene on a session of
        ``parts`` intra-op threads. ``parts = 1`` returns self, as does the torch.export
        form."""
        if parts == 1 or self.runtime == "export":
            return self
        if self.runtime == "onnx":
            return replace(self, module=self._onnx_split(parts, min_rows))
        from citf_core.model.parallel import row_split, scene_split

        split = scene_split if self.scene else row_split
        return replace(self, module=split(self.module, parts, min_rows))

    def _onnx_split(self, parts: int, min_rows: int) -> torch.nn.Module:
        """Sessions of this export's model.onnx for :class:`OnnxSplit`, its hash checked
        again (the file is read anew); the loaded session is one of them where its thread
        count fits, rather than made twice."""
        from citf_core.model.onnx_parallel import OnnxSplit
        from citf_core.model.onnx_program import ONNX_FILE, OnnxModel, load_onnx

        check_file_hash(self.manifest, ONNX_HASH_KEY, self.path / ONNX_FILE)
        h = self.history_steps
        loaded = self.module if isinstance(self.module, OnnxModel) else None

        def session(threads: int) -> OnnxModel:
            if loaded is not None and loaded.threads == threads:
                return loaded
            return load_onnx(self.path, h, threads)

        singles = [session(1), *(load_onnx(self.path, h, threads=1) for _ in range(parts - 1))]
        return OnnxSplit(session(parts), singles, min_rows)

    @property
    def scene(self) -> bool:
        """Whether the model reads a SceneBatch (else a Batch of windows)."""
        return self.manifest.get("input_form", "windows") == "scene"

    def predict(self, batch: Batch | SceneBatch) -> Prediction:
        """Run the model on the input form it reads. Windows run in inference mode (no
        gradients, no version counters: faster than ``no_grad``, the same outputs); a
        scene under ``no_grad``, as TorchScript's optimised graph of its row gathers
        cannot run in inference mode."""
        steps = batch.kinematics.shape[-2]
        if steps != self.history_steps:
            raise ValueError(f"model expects {self.history_steps} history steps, got {steps}")
        with torch.no_grad() if self.scene else torch.inference_mode():
            return predict(self.module, batch)


def read_manifest(path: Path) -> dict[str, Any]:
    """Parse and structurally check ``path/manifest.json``."""
    file = path / MANIFEST_FILE
    if not file.is_file():
        raise ValueError(f"{path}: no {MANIFEST_FILE} (is this an exported model directory?)")
    try:
        manifest = json.loads(file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{file}: corrupt manifest: {exc}") from exc
    if not isinstance(manifest, dict):
        raise ValueError(f"{file}: corrupt manifest: not a JSON object")
    missing = [key for key in _REQUIRED if key not in manifest]
    if missing:
        raise ValueError(f"{file}: manifest lacks {missing}")
    if manifest["format_version"] != MANIFEST_FORMAT_VERSION:
        raise ValueError(f"{file}: manifest format {manifest['format_version']} is not supported")
    return manifest


def manifest_sampler(manifest: dict[str, Any]) -> SamplerConfig:
    """The manifest's ``sampler_config`` (for older manifests the training summary's, else
    the defaults on its grid); ValueError if it is not valid or not on the model's grid."""
    from citf_core.sampling.config import SamplerConfig

    summary = manifest.get("training_summary")
    recorded = manifest.get("sampler_config") or (
        summary.get("sampler") if isinstance(summary, dict) else None
    )
    try:
        grid = (
            float(manifest["dt_s"]),
            int(manifest["history_steps"]),
            int(manifest["future_steps"]),
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"manifest dt_s, history_steps and future_steps must be numbers: {exc}"
        ) from exc
    try:
        return SamplerConfig.for_model(recorded, *grid)
    except ValueError as exc:
        raise ValueError(f"manifest {exc}") from exc


def manifest_min_history_steps(manifest: dict[str, Any]) -> int:
    """Grid steps of the manifest's ``min_history_s`` (absent or null: the full history);
    ValueError unless it is a number of seconds the history holds, of at least one step."""
    sampler = manifest_sampler(manifest)
    value = manifest.get("min_history_s")
    if value is None:
        return sampler.history_steps
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"manifest min_history_s must be a number of seconds, got {value!r}")
    steps = sampler.steps_of(value) if math.isfinite(value) else 0
    if not 2 <= steps <= sampler.history_steps:
        raise ValueError(
            f"manifest min_history_s must be between {sampler.dt_s:g} and "
            f"{sampler.history_s:g} s, got {value!r}"
        )
    return steps


def _check_modes(n_modes: Any, names: Any) -> None:
    """ValueError unless ``n_modes`` is a positive int and ``names`` that many strings (the
    service labels every predicted path by its mode's name)."""
    if isinstance(n_modes, bool) or not isinstance(n_modes, int) or n_modes < 1:
        raise ValueError(f"manifest n_modes must be a positive integer, got {n_modes!r}")
    if not isinstance(names, list) or len(names) != n_modes:
        raise ValueError(f"manifest mode_names must list n_modes = {n_modes} names, got {names!r}")
    if not all(isinstance(name, str) for name in names):
        raise ValueError(f"manifest mode_names must be strings, got {names!r}")


def check_compatible(manifest: dict[str, Any], feature_config: FeatureConfig | None) -> None:
    """Raise ValueError unless the manifest's features are of the running code's schema, a
    valid configuration, and (when given) ``feature_config``, its sampler configuration is
    valid and on the model's grid, and it names each of its modes."""
    if manifest["feature_schema_version"] != FEATURE_SCHEMA_VERSION:
        raise ValueError(
            f"model was exported with feature schema version {manifest['feature_schema_version']}, "
            f"the running code computes version {FEATURE_SCHEMA_VERSION}; re-export or retrain it"
        )
    recorded = manifest["feature_config"]
    if not isinstance(recorded, dict):
        raise ValueError(
            f"manifest feature_config is not valid: expected an object, got {recorded!r}"
        )
    try:
        FeatureConfig.from_record(recorded)
    except (TypeError, ValueError) as exc:  # unknown fields, bad values, other schema
        raise ValueError(f"manifest feature_config is not valid: {exc}") from exc
    manifest_min_history_steps(manifest)
    _check_modes(manifest["n_modes"], manifest["mode_names"])
    check_grid(manifest)
    check_signature(manifest)
    if feature_config is None:
        return
    expected = feature_config.to_dict()
    if manifest["feature_config"] != expected:
        diff = sorted(
            k
            for k in set(expected) | set(manifest["feature_config"])
            if manifest["feature_config"].get(k) != expected.get(k)
        )
        raise ValueError(
            f"model was exported with a different feature configuration (differs in {diff}): "
            f"manifest {manifest['feature_config']}, running {expected}"
        )


def load_exported(
    path: str | Path,
    feature_config: FeatureConfig | None = None,
    runtime: str = "torchscript",
    threads: int | None = None,
) -> ExportedModel:
    """Load ``path/model.ts`` (runtime "torchscript"), ``path/model.pt2`` ("export", see
    :mod:`citf_core.model.program`) or ``path/model.onnx`` ("onnx", see
    :mod:`citf_core.model.onnx_program`) after checking ``path/manifest.json`` against the
    running code (and against ``feature_config`` when given; see the module docstring).
    Runtime "auto" is "onnx" where the manifest names a ``model.onnx``, else "torchscript".
    ``threads``: ONNX Runtime's intra-op threads (torch's thread count by default)."""
    if runtime not in (*RUNTIMES, "auto"):
        raise ValueError(f"runtime must be one of auto, {', '.join(RUNTIMES)}, got {runtime!r}")
    root = Path(path)
    if not root.is_dir():
        raise ValueError(f"exported model directory not found: {root}")
    manifest = read_manifest(root)
    check_compatible(manifest, feature_config)
    if runtime == "auto":
        runtime = "onnx" if "onnx_file" in manifest else "torchscript"
    if runtime == "export":
        return _load_program(root, manifest)
    if runtime == "onnx" and manifest.get("input_form", "windows") != "scene":
        raise ValueError(f"{root}: runtime 'onnx' runs scene-centric models only")
    model_file = root / MODEL_FILE
    if not model_file.is_file():
        raise ValueError(f"{root}: no {MODEL_FILE}")
    check_file_hash(manifest, MODEL_HASH_KEY, model_file)
    module = load_script(model_file)
    _check_form(manifest, module, model_file)
    scripted = verify_model(module, manifest)
    if runtime == "onnx":
        return _load_onnx(root, manifest, threads, scripted)
    return ExportedModel(module=module, manifest=manifest, path=root)


def load_script(model_file: Path) -> torch.jit.ScriptModule:
    """``torch.jit.load`` of a file, in eval mode; ValueError when it is not a model."""
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=JIT_DEPRECATION, category=DeprecationWarning)
            module = torch.jit.load(str(model_file), map_location="cpu")
    except Exception as exc:  # torch raises RuntimeError and others for a corrupt archive
        raise ValueError(f"{model_file}: cannot load TorchScript model: {exc}") from exc
    return module.eval()


def verify_model(module: torch.nn.Module, manifest: dict[str, Any]) -> Prediction:
    """ValueError unless ``module`` is the model ``manifest`` records: rebuilt from the
    manifest's kind, config and statistics with the module's weights, it gives the module's
    outputs on a synthetic input (:func:`manifest_probe`), and those have the manifest's
    shapes. Returns the module's outputs on that input."""
    probe = manifest_probe(manifest, wants_scene(module))
    scripted = run_probe(module, probe)
    check_outputs(scripted, manifest, probe.size)
    eager = run_probe(rebuild_from_manifest(manifest, module), probe)
    check_same_outputs(scripted, eager)
    return scripted


def manifest_probe(manifest: dict[str, Any], scene: bool) -> Batch | SceneBatch:
    """The synthetic input of :func:`citf_core.model.integrity.probe_input` on the
    manifest's sampler grid and neighbour count."""
    sampler = manifest_sampler(manifest)
    return probe_input(scene, sampler.history_steps, sampler.max_neighbors)


def _load_program(root: Path, manifest: dict[str, Any]) -> ExportedModel:
    """The ``torch.export`` program beside the manifest, its hash and output shapes checked."""
    from citf_core.model.program import PROGRAM_FILE, load_program

    file = root / PROGRAM_FILE
    if file.is_file():
        check_file_hash(manifest, PROGRAM_HASH_KEY, file)
    form = manifest.get("input_form", "windows")
    program = load_program(root, form, int(manifest["history_steps"]))
    exported = ExportedModel(program, manifest, root, "export")
    probe = manifest_probe(manifest, exported.scene)
    check_outputs(run_probe(program, probe), manifest, probe.size)
    return exported


def _load_onnx(
    root: Path, manifest: dict[str, Any], threads: int | None, scripted: Prediction
) -> ExportedModel:
    """The ONNX graph beside the manifest, its hash checked, whose outputs on the probe must
    be ``scripted``, those of the checked TorchScript model beside it."""
    from citf_core.model.onnx_program import ONNX_FILE, load_onnx

    file = root / ONNX_FILE
    if file.is_file():
        check_file_hash(manifest, ONNX_HASH_KEY, file)
    graph = load_onnx(root, int(manifest["history_steps"]), threads)
    probe = manifest_probe(manifest, scene=True)
    check_same_outputs(run_probe(graph, probe), scripted)
    return ExportedModel(graph, manifest, root, "onnx")


def _check_form(manifest: dict[str, Any], module: torch.nn.Module, model_file: Path) -> None:
    """ValueError unless the model reads the input form its manifest names (a manifest
    without ``input_form`` describes a model of windows)."""
    named = manifest.get("input_form", "windows")
    if named not in ("windows", "scene"):
        raise ValueError(f"manifest input_form must be 'windows' or 'scene', got {named!r}")
    actual = "scene" if wants_scene(module) else "windows"
    if named != actual:
        raise ValueError(
            f"{model_file} reads {actual} but its manifest says input_form {named!r}: "
            "export the model again"
        )
