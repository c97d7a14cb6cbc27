"""One training run end to end: load samples, build, train, summarise."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from citf_core.features import FEATURE_SCHEMA_VERSION, FeatureConfig
from citf_core.model.registry import SCENE_KINDS
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.shards import SampleTensors, load_split
from citf_core.training.config import TrainConfig
from citf_core.training.distributed import finish, init_world
from citf_core.training.loop import RUN_FILES, Trainer, new_model, write_summary


def read_samples_manifest(samples_dir: Path) -> dict[str, Any]:
    """The manifest of a samples folder, refusing a feature schema the code does not make."""
    path = samples_dir / "manifest.json"
    if not path.is_file():
        raise ValueError(
            f"{samples_dir}: not a samples folder (no manifest.json); run `citf data samples`"
        )
    try:
        manifest = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: corrupt samples manifest: {exc}") from exc
    if not isinstance(manifest, dict) or not isinstance(manifest.get("sampler"), dict):
        raise ValueError(f"{path}: not a samples manifest (no sampler configuration)")
    if manifest.get("feature_schema_version") != FEATURE_SCHEMA_VERSION:
        raise ValueError(
            f"{samples_dir}: samples have feature schema {manifest.get('feature_schema_version')}, "
            f"this code makes {FEATURE_SCHEMA_VERSION}: remake them"
        )
    return manifest


def check_same_windows(manifests: dict[str, dict[str, Any]]) -> None:
    """ValueError unless every samples folder cut its windows with one sampler and one
    feature configuration (their tensors are concatenated, their configuration recorded)."""
    first_dir, first = next(iter(manifests.items()))
    for d, m in manifests.items():
        for key in ("sampler", "features"):
            a, b = _filled(key, first.get(key) or {}), _filled(key, m.get(key) or {})
            diff = sorted(k for k in {*a, *b} if a.get(k) != b.get(k))
            if diff:
                raise ValueError(
                    f"{d} and {first_dir} were made with different {key} configurations "
                    f"(differ in {diff}): make them with the same options"
                )


def _filled(key: str, record: dict[str, Any]) -> dict[str, Any]:
    """A sampler record with the fields it predates at their defaults (samples made before
    a field existed were cut as its default cuts them); other records as they are."""
    return {**SamplerConfig().to_dict(), **record} if key == "sampler" else record


def _clear_run(out_dir: Path, replace: bool) -> None:
    """A fresh run may go into ``out_dir`` only if it holds no run (its checkpoints would be
    replaced and its metrics.csv appended to: two models' epochs in one file), or with
    ``replace``, which removes that run's files first."""
    held = [name for name in RUN_FILES if (out_dir / name).exists()]
    if held and not replace:
        raise ValueError(
            f"{out_dir} already holds a training run ({', '.join(held)}): continue it with "
            "--resume, replace it with --force, or give another folder"
        )
    for name in held:
        (out_dir / name).unlink()


def concat(parts: list[SampleTensors]) -> SampleTensors:
    """One SampleTensors of several (same fields)."""
    return SampleTensors.concat(parts)


def load_splits(dirs: list[Path], split: str, windows: bool = True) -> SampleTensors:
    """The ``split`` of every folder that has it, concatenated (``windows``: see
    :func:`load_split`)."""
    parts = [load_split(d, split, windows) for d in dirs if list((d / split).glob("shard-*.npz"))]
    if not parts:
        raise ValueError(f"no {split} samples in {', '.join(map(str, dirs))}")
    return concat(parts)


def _initial_model(
    cfg: TrainConfig,
    model_config: dict[str, Any],
    train: SampleTensors,
    init: Path | None,
    ttc_max_s: float,
) -> torch.nn.Module:
    if init is None:
        return new_model(cfg, model_config, train, ttc_max_s)
    from citf_core.model.checkpoint import load_checkpoint
    from citf_core.model.registry import model_normalization

    ckpt = load_checkpoint(init)
    if ckpt.kind != cfg.model:
        raise ValueError(f"--init {init} holds a {ckpt.kind!r} model, not {cfg.model!r}")
    stats = model_normalization(ckpt.model)
    if stats is not None and stats.ttc_max_s != ttc_max_s:  # its safety inputs scale by it
        raise ValueError(
            f"--init {init} was trained on samples with ttc_max_s {stats.ttc_max_s}, "
            f"these have {ttc_max_s}"
        )
    return ckpt.model.train()


def train_run(
    data_dirs: list[Path],
    val_dirs: list[Path],
    out_dir: Path,
    cfg: TrainConfig,
    model_config: dict[str, Any],
    resume: bool = False,
    init: Path | None = None,
    replace: bool = False,
) -> dict[str, Any]:
    """Train and return the summary (also written to out_dir/summary.json).

    init: a checkpoint to start from (fine-tuning): its architecture and input statistics
    are kept, only the optimisation starts afresh. Without ``resume``, an ``out_dir`` that
    already holds a run is refused, or with ``replace`` cleared of that run's files first.
    """
    manifests = {str(d): read_samples_manifest(d) for d in {*data_dirs, *val_dirs}}
    check_same_windows(manifests)
    if not resume:
        _clear_run(out_dir, replace)
    windows = cfg.model not in SCENE_KINDS  # a scene model reads none
    train = load_splits(data_dirs, "train", windows)
    val = load_splits(val_dirs, "val", windows)
    first = next(iter(manifests.values()))
    described = {"data": [str(d) for d in data_dirs], "val_data": [str(d) for d in val_dirs]}
    return fit_samples(
        train, val, out_dir, cfg, model_config, first, described, resume=resume, init=init
    )


def fit_samples(
    train: SampleTensors,
    val: SampleTensors,
    out_dir: Path,
    cfg: TrainConfig,
    model_config: dict[str, Any],
    manifest: dict[str, Any],
    described: dict[str, Any],
    resume: bool = False,
    init: Path | None = None,
) -> dict[str, Any]:
    """Train on in-memory samples and return the summary (also out_dir/summary.json).

    manifest: the samples' manifest (its sampler and feature configuration are recorded);
    described: what the data was, recorded in the summary as is.
    """
    world = init_world()
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {
        "train_config": cfg.to_dict(),
        "train_samples": len(train),
        "val_samples": len(val),
        **described,
        "sampler": manifest["sampler"],
        "features": manifest.get("features"),
        "world_size": world.size,
        "device": str(world.device),
        "torch_threads": torch.get_num_threads(),
    }
    ttc_max_s = FeatureConfig.from_record(summary["features"]).ttc_max_s
    model = _initial_model(cfg, model_config, train, init, ttc_max_s)
    if init is not None:
        summary["init"] = str(init)
    trainer = Trainer(model, cfg, out_dir, world, summary)
    resumed = trainer.resume() if resume else False
    best = trainer.fit(train, val)
    summary.update(
        {
            "resumed": resumed,
            "epochs": trainer.epoch,
            "steps": trainer.step,
            "train_s": round(trainer.elapsed_s, 1),
            "best_val": best,
        }
    )
    if world.is_main:
        write_summary(out_dir, summary)
    finish(world)
    return summary
