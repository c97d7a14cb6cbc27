"""Model kinds: the one place that maps a kind name to its config and module classes.

Checkpoints and manifests record ``model_kind`` and the config as a dict; rebuilding goes
through :func:`build_model`, so a checkpoint always carries everything needed to load it.
"""

from __future__ import annotations

from typing import Any

from torch import nn

from citf_core.model.citf import CITF
from citf_core.model.config import (
    ADDED_CITF_FIELDS,
    CITFConfig,
    IDMConfig,
    LSTMBaselineConfig,
    PhysicsConfig,
    config_from_dict,
)
from citf_core.model.lstm_baseline import LSTMBaseline
from citf_core.model.normalization import Normalization
from citf_core.model.physics import ConstantAcceleration, ConstantVelocity, LaneFollowingIDM
from citf_core.model.scene_citf import SceneCITF

CONFIG_CLASSES: dict[str, type] = {
    "citf": CITFConfig,
    "citf-scene": CITFConfig,
    "lstm": LSTMBaselineConfig,
    "cv": PhysicsConfig,
    "ca": PhysicsConfig,
    "idm": IDMConfig,
}
TRAINABLE_KINDS = ("citf", "citf-scene", "lstm")
SCENE_KINDS = ("citf-scene",)  # the kinds that read a SceneBatch
CITF_KINDS = ("citf", "citf-scene")  # the paper's target-centric CITF and the scene-centric


def fill_added_fields(kind: str, config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with the fields added since it may have been written (ADDED_CITF_FIELDS,
    whose values build the model of before) where it lacks them."""
    if kind in CITF_KINDS:
        return {**ADDED_CITF_FIELDS, **config}
    return dict(config)


def build_model(
    kind: str, config: dict[str, Any] | None = None, normalization: Normalization | None = None
) -> nn.Module:
    """A fresh model of ``kind`` (a key of CONFIG_CLASSES); config None means defaults."""
    if kind not in CONFIG_CLASSES:
        raise ValueError(f"unknown model kind {kind!r}; choose from {sorted(CONFIG_CLASSES)}")
    cfg = config_from_dict(CONFIG_CLASSES[kind], config or {})
    if kind == "citf":
        return CITF(cfg, normalization)
    if kind == "citf-scene":
        return SceneCITF(cfg, normalization)
    if kind == "lstm":
        return LSTMBaseline(cfg, normalization)
    if kind == "idm":
        return LaneFollowingIDM(cfg)
    return ConstantVelocity(cfg) if kind == "cv" else ConstantAcceleration(cfg)


def model_kind(model: nn.Module) -> str:
    """The kind name of a model built by :func:`build_model`."""
    kinds = {
        CITF: "citf",
        SceneCITF: "citf-scene",
        LSTMBaseline: "lstm",
        ConstantVelocity: "cv",
        ConstantAcceleration: "ca",
        LaneFollowingIDM: "idm",
    }
    for cls, name in kinds.items():
        if type(model) is cls:
            return name
    raise ValueError(f"not a model of this package: {type(model).__name__}")


def model_normalization(model: nn.Module) -> Normalization | None:
    """The input statistics a model carries (None for the physics baselines)."""
    normalizer = getattr(model, "normalizer", None)
    return None if normalizer is None else normalizer.stats()


def model_config(model: nn.Module) -> Any:
    """The frozen config dataclass the model was built from."""
    config = getattr(model, "config", None)
    if config is None:
        raise ValueError(f"{type(model).__name__} carries no config")
    return config
