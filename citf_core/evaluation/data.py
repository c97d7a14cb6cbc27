"""Evaluation data: a samples folder, or a table / native source cut into samples now."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig, make_samples
from citf_core.sampling.recording import grid_recording_of_table
from citf_core.sampling.shards import SampleTensors, load_split, sample_arrays, tensors_from_arrays


def guess_format(path: Path) -> str:
    """'samples' for a folder with manifest.json, 'table' for .parquet/.csv, else an error."""
    if path.is_dir() and (path / "manifest.json").is_file():
        return "samples"
    if path.suffix.lower() in (".parquet", ".csv"):
        return "table"
    raise ValueError(f"{path}: cannot tell the format; give --format")


def _recording_samples(
    df: Any, sampler: SamplerConfig, features: FeatureConfig, stride: int
) -> list[dict]:
    parts = []
    for name, part in df.groupby("recording", sort=True):
        rec = grid_recording_of_table(str(name), part, sampler.dt_s)
        parts += [sample_arrays(s) for s in make_samples(rec, sampler, features, stride=stride)]
    return parts


def load_eval_samples(
    path: Path,
    fmt: str | None,
    split: str,
    sampler: SamplerConfig,
    features: FeatureConfig,
    stride: int,
) -> tuple[SampleTensors, dict[str, Any]]:
    """(samples, a description of the data) for ``citf evaluate``."""
    fmt = fmt or guess_format(path)
    if fmt == "samples":
        return load_split(path, split), {"path": str(path), "format": "samples", "split": split}
    if fmt == "table":
        from citf_core.data.table import read_track_table

        df = read_track_table(path)
    else:
        from citf_core.data.sources import make_source

        df = make_source(fmt).load(path)
    samples = tensors_from_arrays(_recording_samples(df, sampler, features, stride))
    return samples, {"path": str(path), "format": fmt, "stride": stride, "split": "all"}
