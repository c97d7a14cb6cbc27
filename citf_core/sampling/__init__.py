"""The window sampler: grid resampling, target frames, neighbours, labels and samples.

The same functions build the model's inputs offline (the sample maker, for training and
evaluation) and online (the service's session buffer).
"""

from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.grid import resample
from citf_core.sampling.maker import SampleSet, make_samples
from citf_core.sampling.recording import GridRecording, grid_recording
from citf_core.sampling.window import SampleArrays, SceneHistory, build_samples

__all__ = [
    "GridRecording",
    "SampleArrays",
    "SampleSet",
    "SamplerConfig",
    "SceneHistory",
    "build_samples",
    "grid_recording",
    "make_samples",
    "resample",
]
