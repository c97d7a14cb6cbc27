"""``citf evaluate``: a model (exported, checkpoint, cv, ca or idm) on samples or raw data.

Raw data is cut into samples on the fly with the sampler and feature configuration that
the model was trained with (from its manifest or checkpoint), so a model is always judged
on the inputs it was trained for.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from citf_core.batch import Batch
from citf_core.evaluation.accumulate import evaluate_batches
from citf_core.features import FeatureConfig
from citf_core.model.inputs import wants_scene
from citf_core.sampling import SamplerConfig
from citf_core.sampling.missing import drop_and_refill, refill_frames
from citf_core.sampling.shards import SampleTensors
from citf_core.sampling.window import SampleArrays
from citf_core.scene import SceneBatch

PHYSICS = ("cv", "ca", "idm")


@dataclass(frozen=True)
class LoadedModel:
    """A runnable model with the configuration it expects."""

    module: torch.nn.Module
    name: str
    sampler: SamplerConfig
    features: FeatureConfig


def _configs(summary: dict[str, Any] | None, model: Any) -> tuple[SamplerConfig, FeatureConfig]:
    """The training samples' configurations from a checkpoint's summary (defaults on the
    model's grid when it records none)."""
    from citf_core.model.registry import model_config

    summary = summary or {}
    config = model_config(model)
    grid = (config.dt_s, config.history_steps, config.future_steps)
    sampler = SamplerConfig.for_model(summary.get("sampler"), *grid)
    return sampler, FeatureConfig.from_record(summary.get("features"))


def load_any_model(spec: str) -> LoadedModel:
    """'cv' / 'ca' / 'idm', an exported model folder, or a training checkpoint file."""
    from citf_core.model.checkpoint import load_checkpoint
    from citf_core.model.loader import load_exported
    from citf_core.model.registry import build_model

    if spec in PHYSICS:
        return LoadedModel(build_model(spec), spec, SamplerConfig(), FeatureConfig())
    path = Path(spec)
    if path.is_dir():
        exported = load_exported(path)
        return LoadedModel(exported.module, path.name, exported.sampler, exported.features)
    ckpt = load_checkpoint(path)
    sampler, feats = _configs(ckpt.training_summary, ckpt.model)
    return LoadedModel(ckpt.model, f"{path.parent.name}/{path.name}", sampler, feats)


def dropped(batch: Batch, k: int, dt_s: float) -> Batch:
    """The batch with k history frames dropped and refilled (missing-data evaluation)."""
    arrays = SampleArrays(*(getattr(batch, f).numpy() for f in SampleArrays.__dataclass_fields__))
    out = drop_and_refill(arrays, k, dt_s)
    return out.to_batch(
        future_xy_m=batch.future_xy_m,
        future_mask=batch.future_mask,
        lateral=batch.lateral,
        longitudinal=batch.longitudinal,
    )


def dropped_scene(batch: SceneBatch, k: int, dt_s: float) -> SceneBatch:
    """:func:`dropped` for a scene batch: every vehicle loses the same k frames."""
    names = ("kinematics", "safety", "behaviour", "history_mask")
    arrays = {n: getattr(batch, n).numpy() for n in names}
    (kin, saf, beh), mask = refill_frames(
        [arrays["kinematics"], arrays["safety"], arrays["behaviour"]],
        arrays["history_mask"],
        k,
        dt_s,
    )
    as_float = [torch.from_numpy(a.astype(np.float32)) for a in (kin, saf, beh)]
    return replace(
        batch,
        kinematics=as_float[0],
        safety=as_float[1],
        behaviour=as_float[2],
        history_mask=torch.from_numpy(mask),
    )


def batches(
    samples: SampleTensors, size: int, drop: int | None, dt_s: float, scene: bool = False
) -> Iterator[Batch | SceneBatch]:
    """Fixed-size batches of a split (scene batches for a scene-centric model),
    optionally with dropped history frames."""
    for start in range(0, len(samples), size):
        b = samples.batch_for(slice(start, start + size), scene)
        if not drop:
            yield b
        elif isinstance(b, SceneBatch):
            yield dropped_scene(b, drop, dt_s)
        else:
            yield dropped(b, drop, dt_s)


def evaluate_model(
    model: LoadedModel,
    samples: SampleTensors,
    drop_frames: int | None = None,
    batch_size: int = 512,
) -> dict[str, Any]:
    """The metric dict of ``model`` on ``samples``."""
    scene = wants_scene(model.module)
    data = batches(samples, batch_size, drop_frames, model.sampler.dt_s, scene)
    return evaluate_batches(model.module, data, model.sampler.dt_s)  # runs under no_grad


def markdown_table(result: dict[str, Any]) -> str:
    """One-row markdown table of a result dict."""
    rmse = result["rmse_m"]
    head = (
        "| model | samples | "
        + " | ".join(f"RMSE {h} s" for h in rmse)
        + " | ADE | FDE | minADE | minFDE | MR 2 m | brier-minFDE | NLL | lat acc | lon acc"
        + " | lat ECE | lon ECE | mode ECE | in 1σ / 2σ |"
    )
    sep = "|" + "---|" * (head.count("|") - 1)
    acc = result["maneuver_accuracy"]
    cells = [result.get("model", "?"), str(result["samples"]), *(f"{v:.2f}" for v in rmse.values())]
    cells += [f"{result[k]:.2f}" for k in ("ade_m", "fde_m", "min_ade_m", "min_fde_m")]
    cells += [f"{result['miss_rate_2m']:.3f}", f"{result['brier_min_fde_m']:.2f}"]
    cells += [f"{result['nll']:.2f}", f"{acc['lateral']:.3f}", f"{acc['longitudinal']:.3f}"]
    ece = result["maneuver_ece"]
    cells += [f"{ece[head]:.3f}" for head in ("lateral", "longitudinal", "mode")]
    inside = result["inside_sigma"]
    cells.append(f"{inside['1']:.3f} / {inside['2']:.3f}")
    return "\n".join([head, sep, "| " + " | ".join(cells) + " |"])


def write_json(result: dict[str, Any], path: Path) -> None:
    """Write the result (NaN as null, so strict JSON readers accept it)."""

    def clean(x: Any) -> Any:
        if isinstance(x, float) and not np.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        return x

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(clean(result), indent=2) + "\n")
