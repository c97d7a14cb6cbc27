"""One fold: train the recipe on the other folds, score it and CV on this fold's windows.

A fold's result is ``fold-<i>/result.npz`` (per domain: recording names and the
per-recording statistics of the model and of constant velocity) plus ``result.json``
(costs); a fold with a result is not run again, and an interrupted stage resumes from its
``state.pt``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from citf_core.batch import Batch
from citf_core.crossval.data import DomainData, subset
from citf_core.crossval.protocol import REAL, RUN_RECIPE_FILE, Protocol, Recipe, Stage
from citf_core.evaluation.accumulate import STAT_COLUMNS, batch_target_stats
from citf_core.io import atomic_path
from citf_core.model.inputs import wants_scene
from citf_core.model.registry import SCENE_KINDS, build_model
from citf_core.sampling.shards import SampleTensors, load_all_splits
from citf_core.scene import SceneBatch
from citf_core.training.config import TrainConfig
from citf_core.training.run import concat, fit_samples

RESULT_FILE, COST_FILE, DONE_FILE = "result.npz", "result.json", "done.json"
VAL_WINDOWS_WITHOUT_FOLD = 2048  # logged only, when no inner fold is held out
EVAL_BATCH = 512


def fold_dir(out_dir: Path, fold: int) -> Path:
    return out_dir / f"fold-{fold}"


def training_folds(k: int, fold: int, select: str) -> tuple[list[int], int | None]:
    """(training folds, inner validation fold or None) of test fold ``fold``: with
    select "best" the next fold (cyclically) is held out to choose the checkpoint."""
    val = (fold + 1) % k if select == "best" else None
    return [i for i in range(k) if i not in (fold, val)], val


def _stage_data(
    recipe: Recipe,
    stage: Stage,
    domains: list[DomainData],
    train_folds: list[int],
    extra: dict[str, Any],
    seed: int,
) -> SampleTensors:
    windows = recipe.model not in SCENE_KINDS
    parts = []
    for entry in stage.data:
        if entry == REAL:
            parts += [
                subset(d.samples, d.windows(train_folds, recipe.derived, recipe.train_share, seed))
                for d in domains
            ]
        else:
            if entry not in extra:
                # a scene model reads no windows: a tenth of the memory for big sets
                extra[entry] = load_all_splits(Path(entry), windows=windows)
            parts.append(extra[entry])
    return concat(parts)


def _validation(
    domains: list[DomainData], val_fold: int | None, train: SampleTensors, seed: int
) -> SampleTensors:
    if val_fold is not None:
        return concat([subset(d.samples, d.windows([val_fold])) for d in domains])
    g = torch.Generator().manual_seed(seed)
    pick = torch.randperm(len(train), generator=g)[:VAL_WINDOWS_WITHOUT_FOLD].numpy()
    return subset(train, np.sort(pick))


@dataclass(frozen=True)
class _FoldPlan:
    """Which folds train and validate a stage of test fold ``fold`` (None: shared)."""

    fold: int | None
    train_folds: list[int]
    val_fold: int | None


def _train_stage(
    recipe: Recipe,
    stage: Stage,
    stage_dir: Path,
    domains: list[DomainData],
    plan: _FoldPlan,
    manifest: dict[str, Any],
    init: Path | None,
    extra: dict[str, Any],
) -> None:
    """Train one stage into ``stage_dir`` (resuming its state.pt) and mark it done."""
    cfg, model_config = TrainConfig.from_dict({"model": recipe.model, **stage.train})
    train = _stage_data(recipe, stage, domains, plan.train_folds, extra, cfg.seed)
    val = _validation(domains, plan.val_fold, train, cfg.seed)
    described = {
        "data": list(stage.data),
        "derived": list(recipe.derived) if REAL in stage.data else [],
        # the least history a target of the training windows had (None: the full one)
        "short_history_s": _short_history_s(recipe, stage, manifest),
        "cv_fold": plan.fold,
        "train_folds": plan.train_folds if stage.uses_folds else None,
        "val_fold": plan.val_fold,
    }
    resume = (stage_dir / "state.pt").exists()
    summary = fit_samples(
        train, val, stage_dir, cfg, model_config, manifest, described, resume=resume, init=init
    )
    (stage_dir / DONE_FILE).write_text(json.dumps({"train_s": summary["train_s"]}) + "\n")


def _short_history_s(recipe: Recipe, stage: Stage, manifest: dict[str, Any]) -> float | None:
    """The short-history windows' least history (s) where the stage trains on them."""
    if "short" not in recipe.derived or REAL not in stage.data:
        return None
    recorded = ((manifest.get("derived") or {}).get("short") or {}).get("min_history_s")
    return None if recorded is None else float(recorded)


def train_stages(
    recipe: Recipe,
    domains: list[DomainData],
    fold: int | None,
    k: int,
    out_dir: Path,
    manifest: dict[str, Any],
    final: bool = False,
) -> Path | None:
    """Run the recipe's stages for test fold ``fold`` and return the checkpoint chosen.

    fold None runs only the leading stages that use no fold data (they are shared by all
    folds, in ``out_dir/shared``; None is returned when there are none), or with ``final``
    every stage on all k folds, in ``out_dir/final``, each ending with its last
    checkpoint: the model to ship once the cross-validation has judged the recipe. A
    stage with done.json is not trained again.
    """
    train_folds, val_fold = training_folds(k, fold if fold is not None else 0, recipe.select)
    if final:
        train_folds, val_fold = list(range(k)), None
    init: Path | None = None
    extra: dict[str, Any] = {}
    for i, stage in enumerate(recipe.stages):
        shared = not any(s.uses_folds for s in recipe.stages[: i + 1])
        if fold is None and not shared and not final:
            break
        if shared:
            where = out_dir / "shared"
        else:
            where = out_dir / "final" if final else fold_dir(out_dir, fold or 0)
        stage_dir = where / f"stage-{i}"
        if not (stage_dir / DONE_FILE).exists():
            plan = _FoldPlan(fold, train_folds, None if shared else val_fold)
            _train_stage(recipe, stage, stage_dir, domains, plan, manifest, init, extra)
        init = stage_dir / _checkpoint_name(recipe, shared or final)
    return init


def _checkpoint_name(recipe: Recipe, shared_or_final: bool) -> str:
    """The checkpoint a stage hands on: its last, or its best on the inner fold."""
    return "last.pt" if shared_or_final or recipe.select == "last" else "best.pt"


def run_checkpoint(run_dir: Path, fold: int) -> Path:
    """The checkpoint that scored test fold ``fold`` in the cross-validation run
    ``run_dir`` (FileNotFoundError naming it when the fold was not trained there)."""
    source = Recipe.from_spec(str(run_dir / RUN_RECIPE_FILE))
    if not source.trained:
        raise ValueError(f"run {run_dir} is of {source.model}, which has no fold models")
    last = len(source.stages) - 1
    chosen = fold_dir(run_dir, fold) / f"stage-{last}" / _checkpoint_name(source, False)
    if not (chosen.parent / DONE_FILE).is_file():
        raise FileNotFoundError(f"run {run_dir}: fold {fold} has no finished model ({chosen})")
    return chosen


def run_model(run_dir: Path, fold: int) -> torch.nn.Module:
    """The model of :func:`run_checkpoint`, loaded."""
    from citf_core.model.checkpoint import load_checkpoint

    return load_checkpoint(run_checkpoint(run_dir, fold)).model


def _untrained(spec: str) -> torch.nn.Module:
    """A physics baseline by name, or a model trained elsewhere (folder or checkpoint)."""
    from citf_core.evaluation.run import load_any_model

    return load_any_model(spec).module


def window_stats(
    model: torch.nn.Module, samples: SampleTensors, dt_s: float, drop_frames: int
) -> np.ndarray:
    """Per-window statistics of ``model``; with ``drop_frames`` k > 0 every window's
    history loses frames t-8 ... t-(7+k), refilled (citf_core.sampling.missing)."""
    from citf_core.evaluation.run import dropped, dropped_scene

    scene = wants_scene(model)
    batches: Iterator[Batch | SceneBatch] = (
        samples.batch_for(slice(i, i + EVAL_BATCH), scene)
        for i in range(0, len(samples), EVAL_BATCH)
    )
    if drop_frames:
        batches = (
            dropped_scene(b, drop_frames, dt_s)
            if isinstance(b, SceneBatch)
            else dropped(b, drop_frames, dt_s)
            for b in batches
        )
    return batch_target_stats(model, batches, dt_s)


def result_drop_frames(result: Path) -> int:
    """The history frames a fold result was scored without (0 for results older than the
    record)."""
    with np.load(result) as z:
        return int(z["drop_frames"]) if "drop_frames" in z.files else 0


def per_recording(stats: np.ndarray, recording: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(names (R,), summed statistics (R, S)) of per-window ``stats`` (W, S)."""
    names, inverse = np.unique(recording, return_inverse=True)
    sums = np.zeros((names.size, stats.shape[1]), dtype=np.float64)
    np.add.at(sums, inverse, stats)
    return names, sums


def run_fold(
    protocol: Protocol,
    recipe: Recipe,
    domains: list[DomainData],
    fold: int,
    out_dir: Path,
    manifest: dict[str, Any],
    rescore: bool = False,
    drop_frames: int = 0,
) -> Path:
    """Train (if the recipe trains) and score fold ``fold``; returns its result file.
    manifest: the domains' samples manifest (their sampler and features). A fold with a
    result is done, unless ``rescore``: then its checkpoint is scored again and its cost
    record (the training time) kept. ``drop_frames``: score on windows with that many
    history frames missing (the result records it; a result scored otherwise is refused)."""
    from citf_core.model.checkpoint import load_checkpoint

    here = fold_dir(out_dir, fold)
    if (here / RESULT_FILE).exists() and not rescore:
        scored = result_drop_frames(here / RESULT_FILE)
        if scored != drop_frames:
            raise ValueError(
                f"{here / RESULT_FILE} was scored with {scored} frames dropped, not "
                f"{drop_frames}: use another --out"
            )
        return here / RESULT_FILE
    keep_cost = rescore and (here / COST_FILE).exists()
    start = time.monotonic()
    dt_s = float(manifest["sampler"].get("dt_s", 0.2))
    if recipe.trained:
        names = recipe.train_domains or tuple(d.name for d in domains)
        trained_on = [d for d in domains if d.name in names]
        chosen = train_stages(recipe, trained_on, fold, protocol.folds, out_dir, manifest)
        assert chosen is not None  # a trained recipe has a stage on the folds
        model = load_checkpoint(chosen).model
    elif recipe.reuses_run:
        model = run_model(Path(recipe.model), fold)
    elif recipe.members:
        from citf_core.model.ensemble import Ensemble

        model = Ensemble([run_model(Path(m), fold) for m in recipe.members])
    else:
        model = _untrained(recipe.model)
    train_s = time.monotonic() - start
    reference = build_model("cv")
    arrays: dict[str, np.ndarray] = {
        "columns": np.array(STAT_COLUMNS),
        "drop_frames": np.array(drop_frames),
    }
    for d in domains:
        test = subset(d.samples, d.windows([fold]))
        stats = window_stats(model, test, dt_s, drop_frames)
        recordings, model_sums = per_recording(stats, test.recording)
        _, ref_sums = per_recording(
            window_stats(reference, test, dt_s, drop_frames), test.recording
        )
        arrays |= {
            f"{d.name}/recordings": recordings,
            f"{d.name}/model": model_sums,
            f"{d.name}/reference": ref_sums,
        }
    here.mkdir(parents=True, exist_ok=True)
    cost = {
        "fold": fold,
        "train_and_load_s": round(train_s, 1),
        "total_s": round(time.monotonic() - start, 1),
        "torch_threads": torch.get_num_threads(),
    }
    if not keep_cost:
        (here / COST_FILE).write_text(json.dumps(cost, indent=2) + "\n")
    with atomic_path(here / RESULT_FILE) as partial:  # a result file means a finished fold
        np.savez(partial, **arrays)  # type: ignore[arg-type]
    return here / RESULT_FILE
