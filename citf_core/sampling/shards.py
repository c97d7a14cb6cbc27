"""Sample shards on disk (``.npz``) and their loading into torch :class:`Batch` es.

A shard holds every target's window (``Batch`` fields, one row per target) and the
scenes they came from (``vehicle_*`` rows, one per vehicle of each scene; ``scene_*`` one
per scene): ``target_scene`` / ``target_row`` point each target into its scene, so the
same shard feeds the target-centric models and the scene-centric one.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from citf_core.batch import Batch
from citf_core.sampling.maker import SampleSet
from citf_core.scene import SceneBatch

SPLITS = ("train", "val", "test")
_FLOAT32 = ("kinematics", "safety", "behaviour", "future_xy_m")
# scene rows in the shard (and in SceneTable) and their SceneBatch field names
VEHICLE_FIELDS = {
    "vehicle_kinematics": "kinematics",
    "vehicle_safety": "safety",
    "vehicle_behaviour": "behaviour",
    "vehicle_history_mask": "history_mask",
    "vehicle_heading_rad": "vehicle_heading_rad",
    "vehicle_neighbors": "neighbors",
}
SCENE_KEYS = ("scene_size", "scene_origin_xy_m")
_NOT_IN_BATCH = ("vehicle_id", "t_s", "target_scene", "target_row")
# the per-target windows; a scene model needs none of them
WINDOW_KEYS = ("kinematics", "safety", "behaviour", "agent_mask", "history_mask")


def split_of(key: str, train: float = 0.7, val: float = 0.1) -> str:
    """Deterministic split of a group key by its SHA-256: train / val / test."""
    u = int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big") / 2**64
    return "train" if u < train else "val" if u < train + val else "test"


def keep_fraction(key: str, fraction: float) -> bool:
    """Deterministic subsample (the paper's limited-data experiment) by a salted hash."""
    u = int.from_bytes(hashlib.sha256(f"fraction:{key}".encode()).digest()[:8], "big") / 2**64
    return u < fraction


def sample_arrays(samples: SampleSet) -> dict[str, np.ndarray]:
    """The flat arrays of a SampleSet as stored in a shard: per target, then its scene."""
    inp = samples.inputs
    scene = samples.scene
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
        "target_scene": np.zeros(samples.size, np.int64),
        "target_row": scene.targets.astype(np.int64),
        "vehicle_kinematics": scene.kinematics.astype(np.float32),
        "vehicle_safety": scene.safety.astype(np.float32),
        "vehicle_behaviour": scene.behaviour.astype(np.float32),
        "vehicle_history_mask": scene.history_mask,
        "vehicle_heading_rad": scene.vehicle_heading_rad.astype(np.float32),
        "vehicle_neighbors": scene.neighbors.astype(np.int64),
        "scene_size": np.array([scene.kinematics.shape[0]], np.int64),
        "scene_origin_xy_m": scene.scene_origin_xy_m[None].astype(np.float64),
    }


def is_target_key(key: str) -> bool:
    """Whether a shard array has one row per target (else per vehicle or per scene)."""
    return key not in VEHICLE_FIELDS and key not in SCENE_KEYS


def targets_only(arrays: dict[str, np.ndarray], select: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of one SampleSet with only the targets ``select`` (bool (B,)); its scene
    is kept whole."""
    return {k: (v[select] if is_target_key(k) else v) for k, v in arrays.items()}


def merge_arrays(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Shard-style dicts concatenated, each part's ``target_scene`` shifted past the scenes
    of the parts before it."""
    shifted, scenes = [], 0
    for p in parts:
        shifted.append({**p, "target_scene": p["target_scene"] + scenes})
        scenes += int(p["scene_size"].shape[0])
    return {k: np.concatenate([p[k] for p in shifted]) for k in parts[0]}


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
        merged = merge_arrays(self._parts)
        np.savez(self.dir / f"shard-{self.shards:05d}.npz", **merged)  # type: ignore[arg-type]
        self.count += self._buffered
        self.shards += 1
        self._parts, self._buffered = [], 0


@dataclass(frozen=True)
class SceneTable:
    """The scenes of a set of samples: ``vehicles`` holds SceneBatch fields with one row
    per vehicle (neighbour rows local to their scene, -1 padded); scene s is rows
    ``start[s]`` to ``start[s] + size[s]``."""

    vehicles: dict[str, torch.Tensor]
    start: torch.Tensor
    size: torch.Tensor

    @property
    def scenes(self) -> int:
        return int(self.size.shape[0])

    @staticmethod
    def concat(tables: list[SceneTable]) -> SceneTable:
        """One table of several, in order (scene numbers of table i follow table i-1's)."""
        if len(tables) == 1:
            return tables[0]
        size = torch.cat([t.size for t in tables])
        vehicles = {k: torch.cat([t.vehicles[k] for t in tables]) for k in tables[0].vehicles}
        return SceneTable(vehicles, _starts(size), size)


def _starts(size: torch.Tensor) -> torch.Tensor:
    return torch.cumsum(size, 0) - size


@dataclass(frozen=True)
class SampleTensors:
    """All samples of one split in memory as tensors; ``batch(idx)`` makes a Batch and
    ``scene_batch(idx)`` a SceneBatch of the same targets."""

    tensors: dict[str, torch.Tensor]
    recording: np.ndarray
    scenes: SceneTable

    def __len__(self) -> int:
        return int(self.tensors["lateral"].shape[0])

    def _targets(self, index: torch.Tensor | slice) -> dict[str, torch.Tensor]:
        return {k: v[index] for k, v in self.tensors.items() if k not in _NOT_IN_BATCH}

    def batch(self, index: torch.Tensor | slice) -> Batch:
        if "kinematics" not in self.tensors:
            raise ValueError("these samples were loaded without windows: scene models only")
        return Batch(**self._targets(index))

    def scene_batch(self, index: torch.Tensor | slice) -> SceneBatch:
        """The targets ``index`` with every vehicle of their scenes (each scene once)."""
        t = self._targets(index)
        scene = self.tensors["target_scene"][index]
        chosen, inverse = torch.unique(scene, return_inverse=True)
        size = self.scenes.size[chosen]
        start = _starts(size)  # each chosen scene's first row in the batch
        shift = torch.repeat_interleave(start, size)
        rows = torch.repeat_interleave(self.scenes.start[chosen], size) + (
            torch.arange(int(size.sum())) - shift
        )
        v = {name: self.scenes.vehicles[name][rows] for name in VEHICLE_FIELDS.values()}
        nb = v["neighbors"]
        v["neighbors"] = torch.where(nb >= 0, nb + shift[:, None], nb)
        targets = start[inverse] + self.tensors["target_row"][index]
        rest = {k: val for k, val in t.items() if k not in WINDOW_KEYS}
        return SceneBatch(**v, targets=targets, **rest)

    def batch_for(self, index: torch.Tensor | slice, scene: bool) -> Batch | SceneBatch:
        """``scene_batch`` for a scene-centric model, else ``batch``."""
        return self.scene_batch(index) if scene else self.batch(index)

    def scene_order(self, generator: torch.Generator) -> torch.Tensor:
        """A permutation of the targets that visits scenes in random order, each scene's
        targets together (so a batch of consecutive targets holds few whole scenes)."""
        rank = torch.randperm(self.scenes.scenes, generator=generator)
        return torch.sort(rank[self.tensors["target_scene"]], stable=True).indices

    def select(self, index: torch.Tensor) -> SampleTensors:
        """The targets ``index``; the scene table is shared, not copied."""
        recording = self.recording[index.numpy()]
        return SampleTensors({k: v[index] for k, v in self.tensors.items()}, recording, self.scenes)

    @staticmethod
    def concat(parts: list[SampleTensors]) -> SampleTensors:
        """One SampleTensors of several, scene numbers shifted; the windows are kept only
        if every part has them."""
        if len(parts) == 1:
            return parts[0]
        shifted, scenes = [], 0
        for p in parts:
            shifted.append({**p.tensors, "target_scene": p.tensors["target_scene"] + scenes})
            scenes += p.scenes.scenes
        common = [k for k in shifted[0] if all(k in t for t in shifted)]
        tensors = {k: torch.cat([t[k] for t in shifted]) for k in common}
        recording = np.concatenate([p.recording for p in parts])
        return SampleTensors(tensors, recording, SceneTable.concat([p.scenes for p in parts]))


def tensors_from_arrays(parts: list[dict[str, np.ndarray]]) -> SampleTensors:
    """SampleTensors of shard-style array dicts (as :func:`sample_arrays` makes them)."""
    if not parts:
        raise ValueError("no samples")
    if any("target_scene" not in p for p in parts):
        raise ValueError("these samples hold no scenes (made by an older version): remake them")
    merged = merge_arrays(parts)
    recording = merged.pop("recording")
    size = torch.from_numpy(merged.pop("scene_size"))
    merged.pop("scene_origin_xy_m")
    vehicles = {VEHICLE_FIELDS[k]: torch.from_numpy(merged.pop(k)) for k in list(VEHICLE_FIELDS)}
    tensors = {
        k: torch.from_numpy(v.astype(np.float32) if k in ("origin_xy_m", "heading_rad") else v)
        for k, v in merged.items()
    }
    return SampleTensors(tensors, recording, SceneTable(vehicles, _starts(size), size))


def _read(file: Path, windows: bool) -> dict[str, np.ndarray]:
    with np.load(file) as z:
        return {k: z[k] for k in z.files if windows or k not in WINDOW_KEYS}


def load_split(samples_dir: Path, split: str, windows: bool = True) -> SampleTensors:
    """Every shard of ``split`` under ``samples_dir``, concatenated; without ``windows``
    only the scenes and the targets' futures and labels (a scene model's data, a tenth of
    the memory)."""
    files = sorted((samples_dir / split).glob("shard-*.npz"))
    if not files:
        raise ValueError(f"no shards for split {split!r} under {samples_dir}")
    return tensors_from_arrays([_read(f, windows) for f in files])


def load_all_splits(samples_dir: Path, windows: bool = True) -> SampleTensors:
    """Every window of a samples folder, whatever split it was written to (``citf cv``
    makes its own folds); ``windows`` as for :func:`load_split`."""
    files = [f for split in SPLITS for f in sorted((samples_dir / split).glob("shard-*.npz"))]
    if not files:
        raise ValueError(f"{samples_dir}: holds no samples")
    return tensors_from_arrays([_read(f, windows) for f in files])
