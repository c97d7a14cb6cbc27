"""Whether a loaded model is the one its manifest describes.

The manifest records the SHA-256 of each model file, the kind, config and normalisation
the model was built from, and the shapes of its outputs. A file copied beside another
model's manifest, or a manifest edited after export, would otherwise be served under a
name, metrics and mode labels that are not its own. The checks: the file's hash; the
model rebuilt from the manifest (kind, config, statistics) with the file's weights gives
the file's outputs on one small synthetic input; those outputs have the recorded shapes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import torch
from torch import nn

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS, N_BEHAVIOUR, Batch
from citf_core.errors import one_line
from citf_core.model.inputs import predict
from citf_core.model.prediction import Prediction
from citf_core.scene import SceneBatch

MODEL_HASH_KEY = "model_sha256"
PROGRAM_HASH_KEY = "program_sha256"
ONNX_HASH_KEY = "onnx_sha256"
OUTPUT_SIGNATURE_KEY = "output_signature"
REFRESH_HINT = "export it again (or citf export --refresh-manifest --out DIR)"
# eager and TorchScript kernels round differently; a model of another config is far off
SAME_OUTPUT_RTOL, SAME_OUTPUT_ATOL = 1e-4, 1e-4
PROBE_SPEED_MPS = 10.0  # the synthetic vehicles' speed along x
PROBE_SPACING_M = 12.0  # and their spacing
PROBE_ACCEL_MPS2 = 0.5  # non-zero, so that constant velocity and acceleration differ
OUTPUT_FIELDS = ("mu_m", "sigma_m", "rho", "mode_prob", "lateral_prob", "longitudinal_prob")


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def output_signature(n_modes: int, future_steps: int) -> dict[str, list[int | str]]:
    """Shapes of the model's outputs per field, "B" the number of targets: M modes, F
    future steps, the lateral and longitudinal maneuver classes."""
    m, f = n_modes, future_steps
    return {
        "mu_m": ["B", m, f, 2],
        "sigma_m": ["B", m, f, 2],
        "rho": ["B", m, f],
        "mode_prob": ["B", m],
        "lateral_prob": ["B", len(LATERAL_MANEUVERS)],
        "longitudinal_prob": ["B", len(LONGITUDINAL_MANEUVERS)],
    }


def model_version(manifest: dict[str, Any]) -> str:
    """First 12 hex digits of the SHA-256 of the model file's hash and the manifest
    (canonical JSON): editing either changes the version."""
    text = json.dumps(manifest, sort_keys=True, separators=(",", ":"))
    payload = f"{manifest.get(MODEL_HASH_KEY, '')}\n{text}".encode()
    return hashlib.sha256(payload).hexdigest()[:12]


def check_file_hash(manifest: dict[str, Any], key: str, file: Path) -> None:
    """ValueError unless ``manifest[key]`` is the SHA-256 of ``file``."""
    recorded = manifest.get(key)
    if not isinstance(recorded, str):
        raise ValueError(f"manifest lacks {key}, the hash of {file.name}: {REFRESH_HINT}")
    actual = file_sha256(file)
    if actual != recorded:
        raise ValueError(
            f"{file} is not the model its manifest describes (SHA-256 {actual[:12]}, manifest "
            f"{key} {recorded[:12]}): copy a model directory whole, or export it again"
        )


def check_signature(manifest: dict[str, Any]) -> None:
    """ValueError unless the recorded output signature is the one ``n_modes`` and
    ``future_steps`` imply (a manifest edited in one place but not the other)."""
    recorded = manifest.get(OUTPUT_SIGNATURE_KEY)
    if recorded is None:
        raise ValueError(f"manifest lacks {OUTPUT_SIGNATURE_KEY}: {REFRESH_HINT}")
    expected = output_signature(manifest["n_modes"], manifest["future_steps"])
    if recorded != expected:
        raise ValueError(
            f"manifest {OUTPUT_SIGNATURE_KEY} {recorded} is not the one of n_modes = "
            f"{manifest['n_modes']} and future_steps = {manifest['future_steps']}: {expected}"
        )


def check_grid(manifest: dict[str, Any]) -> None:
    """ValueError unless the manifest's grid (dt_s, history_steps, future_steps) is its
    model config's: the model was built for that grid and reads no other."""
    config = manifest.get("model_config")
    if not isinstance(config, dict):
        raise ValueError(f"manifest model_config must be an object, got {config!r}")
    for key in ("dt_s", "history_steps", "future_steps"):
        if key in config and config[key] != manifest[key]:
            raise ValueError(
                f"manifest {key} = {manifest[key]!r} is not its model_config's {config[key]!r} "
                "(the model was built for that grid)"
            )


def rebuild_from_manifest(
    manifest: dict[str, Any], module: nn.Module, fill_defaults: bool = False
) -> nn.Module:
    """The eager model the manifest records (kind, config, statistics) holding ``module``'s
    weights; ValueError when they do not fit (another kind or size of model).

    ``fill_defaults`` takes today's defaults for config fields the record lacks (written
    before they existed): only for refreshing a manifest, whose caller then checks that
    the model so built reproduces the file's outputs."""
    from citf_core.model.checkpoint import rebuild_model
    from citf_core.model.params import count_parameters
    from citf_core.model.registry import fill_added_fields

    kind = manifest["model_kind"]
    _check_kind(manifest, module)
    config = fill_added_fields(kind, dict(manifest["model_config"]))
    defaults = _default_config(kind)
    if fill_defaults:
        config = {**defaults, **config}
    missing = sorted(set(defaults) - set(config))
    if missing:
        raise ValueError(
            f"manifest model_config lacks {missing} (written before they existed): {REFRESH_HINT}"
        )
    try:
        model = rebuild_model(kind, config, manifest.get("normalization"))
        model.load_state_dict(module.state_dict())
    except (TypeError, ValueError, RuntimeError, KeyError) as exc:
        name = getattr(module, "original_name", type(module).__name__)
        raise ValueError(
            f"the model file (a {name}) is not the model_kind {kind!r} of the config its "
            f"manifest records: {one_line(exc, first_only=True)}"
        ) from exc
    recorded = manifest.get("parameter_count")
    if recorded is not None and recorded != count_parameters(model):
        raise ValueError(
            f"manifest parameter_count {recorded} is not the model's {count_parameters(model)}"
        )
    return model.eval()


def _default_config(kind: str) -> dict[str, Any]:
    """Today's default config of ``kind`` as a record ({} for an unknown kind)."""
    from citf_core.model.registry import CONFIG_CLASSES

    cls = CONFIG_CLASSES.get(kind)
    return {} if cls is None else dict(cls().to_dict())


def _check_kind(manifest: dict[str, Any], module: nn.Module) -> None:
    """ValueError unless a scripted module is of the class ``model_kind`` names."""
    from citf_core.model.registry import build_model

    name = getattr(module, "original_name", None)
    if name is None:  # not TorchScript: the weights and outputs decide
        return
    try:
        expected = type(build_model(manifest["model_kind"])).__name__
    except (TypeError, ValueError) as exc:
        raise ValueError(f"manifest model_kind: {exc}") from exc
    if name != expected:
        raise ValueError(
            f"the model file is a {name}, its manifest says model_kind "
            f"{manifest['model_kind']!r} (a {expected})"
        )


def probe_input(scene: bool, history_steps: int, max_neighbors: int) -> Batch | SceneBatch:
    """A small synthetic input of the model's form: three vehicles in a row along x at
    constant speed, fully observed over ``history_steps``; windows of K = max_neighbors
    slots (two filled) or a scene whose neighbour tables hold K rows."""
    v, h = 3, history_steps
    t_s = (torch.arange(h, dtype=torch.float32) - (h - 1)) * 0.2
    kin = torch.zeros(v, h, 6)
    kin[:, :, 0] = PROBE_SPACING_M * torch.arange(v, dtype=torch.float32)[:, None] + (
        PROBE_SPEED_MPS * t_s
    )
    kin[:, :, 2] = PROBE_SPEED_MPS
    kin[:, :, 4] = PROBE_ACCEL_MPS2
    safety = torch.zeros(v, h, 5)
    safety[:, :, 0] = 10.0  # no approaching neighbour: TTC at its cap
    behaviour = torch.zeros(v, h, N_BEHAVIOUR)
    if scene:
        neighbors = torch.full((v, max_neighbors), -1, dtype=torch.long)
        for j in range(min(max_neighbors, v - 1)):
            neighbors[:, j] = (torch.arange(v) + j + 1) % v
        return SceneBatch(
            kinematics=kin,
            safety=safety,
            behaviour=behaviour,
            history_mask=torch.ones(v, h, dtype=torch.bool),
            vehicle_heading_rad=torch.zeros(v),
            neighbors=neighbors,
            targets=torch.arange(2),
            origin_xy_m=torch.zeros(2, 2),
            heading_rad=torch.zeros(2),
        )
    return _windows(kin, safety, behaviour, max_neighbors + 1)


def _windows(kin: torch.Tensor, safety: torch.Tensor, behaviour: torch.Tensor, n: int) -> Batch:
    """Two targets (vehicles 0 and 1), each with the others in its window's N slots,
    positions relative to the target's current one."""
    h, slots = kin.shape[1], min(n, kin.shape[0])
    rows = torch.tensor([[0, 1, 2], [1, 0, 2]])[:, :slots]  # (2, slots): slot 0 the target

    def fill(x: torch.Tensor) -> torch.Tensor:
        out = torch.zeros(2, n, h, x.shape[-1])
        out[:, :slots] = x[rows]
        return out

    kinematics = fill(kin)
    kinematics[:, :slots, :, :2] -= kin[rows[:, 0], -1, :2][:, None, None, :]
    agent_mask = torch.zeros(2, n, dtype=torch.bool)
    agent_mask[:, :slots] = True
    return Batch(
        kinematics=kinematics,
        safety=fill(safety),
        behaviour=fill(behaviour),
        agent_mask=agent_mask,
        history_mask=agent_mask[:, :, None].expand(2, n, h).clone(),
        origin_xy_m=torch.zeros(2, 2),
        heading_rad=torch.zeros(2),
    )


def check_outputs(prediction: Prediction, manifest: dict[str, Any], batch_size: int) -> None:
    """ValueError unless each output has the manifest's recorded shape."""
    signature = output_signature(manifest["n_modes"], manifest["future_steps"])
    for name in OUTPUT_FIELDS:
        shape = tuple(getattr(prediction, name).shape)
        want = tuple(batch_size if d == "B" else d for d in signature[name])
        if shape != want:
            raise ValueError(
                f"the model's {name} is {shape} on a synthetic input of {batch_size} targets, "
                f"its manifest says {want} (n_modes {manifest['n_modes']}, future_steps "
                f"{manifest['future_steps']})"
            )


def check_same_outputs(model: Prediction, manifest_model: Prediction) -> None:
    """ValueError unless the file's outputs are those of the model its manifest records."""
    for name in OUTPUT_FIELDS:
        a, b = getattr(model, name), getattr(manifest_model, name)
        if a.shape != b.shape or not torch.allclose(
            a, b, rtol=SAME_OUTPUT_RTOL, atol=SAME_OUTPUT_ATOL
        ):
            raise ValueError(
                f"the model file's {name} differs from that of the model its manifest records "
                "(kind, model_config, normalization): the manifest was edited, or belongs to "
                "another model"
            )


def run_probe(module: nn.Module, batch: Batch | SceneBatch) -> Prediction:
    """One forward pass without gradients; a model that cannot run it is refused."""
    try:
        with torch.no_grad():
            return predict(module, batch)
    except Exception as exc:  # TorchScript raises its own errors for inputs it refuses
        raise ValueError(
            f"the model fails on a synthetic input of its manifest's form: {one_line(exc)}"
        ) from exc
