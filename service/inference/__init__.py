"""The inference worker (owner of the model) and the mapping of its output to paths."""

from service.inference.paths import WorldPaths, world_paths
from service.inference.worker import InferenceResult, InferenceWorker, QueueFullError

__all__ = ["InferenceResult", "InferenceWorker", "QueueFullError", "WorldPaths", "world_paths"]
