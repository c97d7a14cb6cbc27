"""Sample shards on disk (``.npz``) and their loading into torch :class:`Batch` es."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from citf_core.batch import Batch
from citf_core.sampling.maker import SampleSet

SPLITS = ("train", "val", "test")
_FLOAT32 = ("kinematics", "safety", "behaviour", "future_xy_m")


def split_of(key: str, train: float = 0.7, val: float = 0.1) -> str:
    """Deterministic split of a group key by its SHA-256: train / val / test."""
    u = int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big") / 2**64
    return "train" if u < train else "val" if u < train + val else "test"


def keep_fraction(key: str, fraction: float) -> bool:
    """Deterministic subsample (the paper's limited-data experiment) by a salted hash."""
    u = int.from_bytes(hashlib.sha256(f"fraction:{key}".encode()).digest()[:8], "big") / 2**64
    return u < fraction


def sample_arrays(samples: SampleSet) -> dict[str, np.ndarray]:
    """The flat arrays of a SampleSet as stored in a shard."""
    inp = samples.inputs
    return {
        "kinematics": inp.kinematics.astype(np.float32),
        "safety": inp.safety.astype(np.float32),
        "behaviour": inp.behaviour.astype(np.float32),
        "agent_mask": inp.agent_mask,
        "history_mask": inp.history_mask,
        "origin_xy_m": inp.origin_xy_m,
        "heading_rad": inp.heading_rad,
        "future_xy_m": samples.future_xy_m.astype(np.float32),
        "future_mask": samples.future_mask,
        "lateral": samples.lateral.astype(np.int64),
        "longitudinal": samples.longitudinal.astype(np.int64),
        "vehicle_id": samples.vehicle_id.astype(np.int64),
        "t_s": samples.t_s,
        "recording": np.full(samples.size, samples.recording),
    }


class ShardWriter:
    """Buffers samples of one split and writes ``DIR/<split>/shard-NNNNN.npz`` files."""

    def __init__(self, out_dir: Path, split: str, shard_size: int = 4096) -> None:
        self.dir = out_dir / split
        self.dir.mkdir(parents=True, exist_ok=True)
        self.shard_size = shard_size
        self._parts: list[dict[str, np.ndarray]] = []
        self._buffered = 0
        self.shards = 0
        self.count = 0

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        self._parts.append(arrays)
        self._buffered += len(arrays["lateral"])
        if self._buffered >= self.shard_size:
            self.flush()

    def flush(self) -> None:
        if not self._buffered:
            return
        merged = {k: np.concatenate([p[k] for p in self._parts]) for k in self._parts[0]}
        np.savez(self.dir / f"shard-{self.shards:05d}.npz", **merged)  # type: ignore[arg-type]
        self.count += self._buffered
        self.shards += 1
        self._parts, self._buffered = [], 0


@dataclass(frozen=True)
class SampleTensors:
    """All samples of one split in memory as tensors; ``batch(idx)`` makes a Batch."""

    tensors: dict[str, torch.Tensor]
    recording: np.ndarray

    def __len__(self) -> int:
        return int(self.tensors["lateral"].shape[0])

    def batch(self, index: torch.Tensor | slice) -> Batch:
        t = {k: v[index] for k, v in self.tensors.items() if k not in ("vehicle_id", "t_s")}
        return Batch(**t)


def tensors_from_arrays(parts: list[dict[str, np.ndarray]]) -> SampleTensors:
    """SampleTensors of shard-style array dicts (as :func:`sample_arrays` makes them)."""
    if not parts:
        raise ValueError("no samples")
    merged = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    recording = merged.pop("recording")
    tensors = {
        k: torch.from_numpy(v.astype(np.float32) if k in ("origin_xy_m", "heading_rad") else v)
        for k, v in merged.items()
    }
    return SampleTensors(tensors, recording)


def load_split(samples_dir: Path, split: str) -> SampleTensors:
    """Every shard of ``split`` under ``samples_dir``, concatenated."""
    files = sorted((samples_dir / split).glob("shard-*.npz"))
    if not files:
        raise ValueError(f"no shards for split {split!r} under {samples_dir}")
    return tensors_from_arrays([dict(np.load(f)) for f in files])


def load_all_splits(samples_dir: Path) -> SampleTensors:
    """Every window of a samples folder, whatever split it was written to (``citf cv``
    makes its own folds)."""
    files = [f for split in SPLITS for f in sorted((samples_dir / split).glob("shard-*.npz"))]
    if not files:
        raise ValueError(f"{samples_dir}: holds no samples")
    return tensors_from_arrays([dict(np.load(f)) for f in files])
