"""CITF, its baselines, checkpoints and TorchScript export (see docs/model.md).

Every model takes the raw tensors of :class:`citf_core.batch.Batch` and returns
:class:`PredictionTensors`; :func:`predict` wraps that into a checked :class:`Prediction`.
Exported models are loaded with :func:`load_exported` only.
"""

from citf_core.model.checkpoint import (
    Checkpoint,
    load_checkpoint,
    rebuild_model,
    save_checkpoint,
)
from citf_core.model.citf import CITF
from citf_core.model.config import CITFConfig, LSTMBaselineConfig, PhysicsConfig
from citf_core.model.export import build_manifest, export_model, script_model
from citf_core.model.inputs import predict
from citf_core.model.loader import ExportedModel, load_exported
from citf_core.model.lstm_baseline import LSTMBaseline
from citf_core.model.normalization import Normalization, fit_normalization
from citf_core.model.params import count_parameters, parameter_table
from citf_core.model.physics import ConstantAcceleration, ConstantVelocity
from citf_core.model.prediction import MODE_NAMES, Prediction, PredictionTensors
from citf_core.model.registry import build_model, model_kind

__all__ = [
    "CITF",
    "MODE_NAMES",
    "CITFConfig",
    "Checkpoint",
    "ConstantAcceleration",
    "ConstantVelocity",
    "ExportedModel",
    "LSTMBaseline",
    "LSTMBaselineConfig",
    "Normalization",
    "PhysicsConfig",
    "Prediction",
    "PredictionTensors",
    "build_manifest",
    "build_model",
    "count_parameters",
    "export_model",
    "fit_normalization",
    "load_checkpoint",
    "load_exported",
    "model_kind",
    "parameter_table",
    "predict",
    "rebuild_model",
    "save_checkpoint",
    "script_model",
]
