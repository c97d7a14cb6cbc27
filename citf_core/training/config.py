"""Training configuration (the paper's defaults where it gives them)."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from citf_core.model.registry import TRAINABLE_KINDS

# field annotations are strings under `from __future__ import annotations`
_TYPES: dict[Any, type] = {"str": str, "int": int, "float": float}


@dataclass(frozen=True)
class TrainConfig:
    """How one model is trained.

    epochs: upper bound; time_budget_s stops earlier (checked every batch, 0 = none).
    lr_max/lr_min: CosineAnnealingWarmRestarts from 1e-3 down to 1e-5, first restart after
    restart_epochs epochs (each cycle twice as long). mse_pretrain_epochs: epochs of plain
    MSE on the ground-truth maneuver's mode before the multi-task loss. grad_clip: max
    gradient norm. log_var_limit: bound of the learned log-variances (see loss.py).
    maneuver_weight: weight of the maneuver cross-entropy beside the learned-weight RMSE and
    NLL terms (1: the paper's sum).
    weight_decay: AdamW's decoupled decay of the model's weights (0: plain Adam).
    ema_decay: validate, save and ship an exponential moving average of the weights,
    updated every step with this decay (0: the weights themselves).
    normalization_samples: training samples used to fit the input statistics.
    """

    model: str = "citf"  # one of TRAINABLE_KINDS
    ablation: str = "F"
    epochs: int = 30
    batch_size: int = 64
    lr_max: float = 1e-3
    lr_min: float = 1e-5
    restart_epochs: int = 2
    mse_pretrain_epochs: int = 1
    grad_clip: float = 5.0
    log_var_limit: float = 3.0
    maneuver_weight: float = 1.0
    weight_decay: float = 0.0
    ema_decay: float = 0.0
    seed: int = 0
    time_budget_s: float = 0.0
    threads: int = 0
    normalization_samples: int = 20000
    eval_batch_size: int = 512

    def __post_init__(self) -> None:
        for f in fields(self):  # a JSON config can hold any type ("16", 2.5, true)
            value, want = getattr(self, f.name), _TYPES[f.type]
            kinds = (int, float) if want is float else (want,)  # an int is a float too
            ok = isinstance(value, kinds) and not isinstance(value, bool)
            if not ok or (want is float and math.isnan(value)):
                raise ValueError(f"{f.name} must be {want.__name__}, got {value!r}")
        if self.model not in TRAINABLE_KINDS:
            raise ValueError(
                f"model must be one of {', '.join(TRAINABLE_KINDS)}, got {self.model!r}"
            )
        for name in (
            "epochs",
            "batch_size",
            "restart_epochs",
            "normalization_samples",
            "eval_batch_size",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1")
        for name in ("lr_max", "lr_min", "grad_clip", "log_var_limit", "maneuver_weight"):
            if not math.isfinite(getattr(self, name)) or getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive")
        if self.time_budget_s < 0 or self.mse_pretrain_epochs < 0 or self.threads < 0:
            raise ValueError("time_budget_s, mse_pretrain_epochs and threads must be >= 0")
        for name in ("weight_decay", "ema_decay"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"{name} must be in [0, 1)")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_file(path: Path | None, **overrides: Any) -> tuple[TrainConfig, dict[str, Any]]:
        """(TrainConfig, model config overrides) from a JSON file plus CLI overrides.

        The file holds TrainConfig fields and optionally "model_config": {...}.
        """
        data: dict[str, Any] = {}
        if path is not None:
            try:
                data = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise ValueError(f"{path}: cannot read config: {exc}") from exc
            if not isinstance(data, dict):
                raise ValueError(f"{path}: config must be a JSON object")
        return TrainConfig.from_dict(data, **overrides)

    @staticmethod
    def from_dict(data: dict[str, Any], **overrides: Any) -> tuple[TrainConfig, dict[str, Any]]:
        """As :meth:`from_file`, from an already parsed JSON object."""
        data = dict(data)
        model_config = data.pop("model_config", {}) or {}
        if not isinstance(model_config, dict):
            raise ValueError("model_config must be a JSON object")
        known = {f.name for f in fields(TrainConfig)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown training config keys: {unknown}")
        data.update({k: v for k, v in overrides.items() if v is not None})
        return TrainConfig(**data), dict(model_config)
