"""Training: the multi-task loss, the loop (checkpoints, resume, DDP) and its config."""

from citf_core.training.config import TrainConfig
from citf_core.training.loop import Trainer, new_model

__all__ = ["TrainConfig", "Trainer", "new_model"]
