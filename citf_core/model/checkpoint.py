"""Training checkpoints (nanoGPT style): the file carries its own config and rebuilds the model.

Format, a ``torch.save`` dict:
    format_version: 1
    model_kind: a key of CONFIG_CLASSES ("citf", "citf-scene", "lstm", the physics kinds)
    model_config: the config dataclass as a dict
    state_dict: the module's parameters and buffers (normalisation buffers included)
    normalization: Normalization.to_dict(), or None for the physics baselines
    training_summary: optional dict (data, epochs, ...); metrics: optional dict
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import torch
from torch import nn

from citf_core.model.normalization import Normalization
from citf_core.model.registry import (
    CONFIG_CLASSES,
    build_model,
    fill_added_fields,
    model_config,
    model_kind,
    model_normalization,
)

CHECKPOINT_FORMAT_VERSION = 1
_REQUIRED = ("format_version", "model_kind", "model_config", "state_dict")


@dataclass(frozen=True)
class Checkpoint:
    """A rebuilt model with what its checkpoint recorded about it."""

    model: nn.Module
    kind: str
    training_summary: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)


def save_checkpoint(
    path: str | Path,
    model: nn.Module,
    training_summary: dict[str, Any] | None = None,
    metrics: dict[str, Any] | None = None,
) -> Path:
    """Write ``model`` and its config to ``path``; returns the path."""
    stats = model_normalization(model)
    payload = {
        "format_version": CHECKPOINT_FORMAT_VERSION,
        "model_kind": model_kind(model),
        "model_config": model_config(model).to_dict(),
        "state_dict": model.state_dict(),
        "normalization": None if stats is None else stats.to_dict(),
        "training_summary": dict(training_summary or {}),
        "metrics": dict(metrics or {}),
    }
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(payload, out)
    return out


def _read(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ValueError(f"checkpoint not found: {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for truncated or foreign files
        raise ValueError(f"cannot read checkpoint {path}: {exc}") from exc
    if not isinstance(payload, dict) or any(key not in payload for key in _REQUIRED):
        raise ValueError(f"{path} is not a citf checkpoint (needs keys {list(_REQUIRED)})")
    if payload["format_version"] != CHECKPOINT_FORMAT_VERSION:
        raise ValueError(f"{path}: checkpoint format {payload['format_version']} is not supported")
    return payload


def rebuild_model(
    kind: str, config: dict[str, Any], normalization: dict[str, Any] | None
) -> nn.Module:
    """The untrained model a checkpoint or manifest records (kind, model config,
    normalisation statistics); a record that lacks a field of today's config was written by
    an older version and is refused (a default would silently build another model), but
    for the added fields whose values build that older model (fill_added_fields)."""
    if kind in CONFIG_CLASSES:
        config = fill_added_fields(kind, config)
        missing = sorted({f.name for f in fields(CONFIG_CLASSES[kind])} - set(config))
        if missing:
            raise ValueError(
                f"model config lacks {missing}: written by an older version; retrain or "
                "re-export it"
            )
    stats = None if normalization is None else Normalization.from_dict(normalization)
    return build_model(kind, config, stats)


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Rebuild the model a checkpoint describes and load its weights (eval mode)."""
    p = Path(path)
    payload = _read(p)
    try:
        model = rebuild_model(
            payload["model_kind"], dict(payload["model_config"]), payload.get("normalization")
        )
        model.load_state_dict(payload["state_dict"])
    except (TypeError, RuntimeError) as exc:
        raise ValueError(f"{p}: checkpoint does not match its model config: {exc}") from exc
    model.eval()
    return Checkpoint(
        model=model,
        kind=payload["model_kind"],
        training_summary=dict(payload.get("training_summary") or {}),
        metrics=dict(payload.get("metrics") or {}),
    )
