"""``citf cv``: check everything, run the folds (in parallel processes), write the report."""

from __future__ import annotations

import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from citf_core.crossval.data import DomainData, load_domain, read_manifests
from citf_core.crossval.fold import run_checkpoint, run_fold, train_stages
from citf_core.crossval.protocol import REAL, RUN_RECIPE_FILE, Protocol, Recipe
from citf_core.crossval.report import cv_report
from citf_core.sampling.missing import DROP_CHOICES

REPORT_FILE = "cv.json"


# the citf data samples option that makes each kind of derived copy
DERIVED_FLAGS = {"short": "short-history SECONDS", "thin": "thin KEEP"}


def _check(
    protocol: Protocol, recipe: Recipe, folds: list[int]
) -> tuple[list[DomainData], dict[str, Any]]:
    """(every domain loaded, their samples manifest), refusing what would fail later: bad
    folds, unknown training domains, extra samples cut unlike the domains'."""
    bad = [f for f in folds if not 0 <= f < protocol.folds]
    if bad or not folds or len(set(folds)) != len(folds):
        raise ValueError(f"folds to run must be distinct, in 0..{protocol.folds - 1}: {folds}")
    names = [d.name for d in protocol.domains]
    unknown = sorted(set(recipe.train_domains or ()) - set(names))
    if unknown:
        raise ValueError(f"recipe {recipe.name}: train_domains {unknown} not in {names}")
    domains = [load_domain(d, protocol.folds) for d in protocol.domains]
    held = {str(k) for d in domains for k in np.unique(d.derived)}
    missing = [k for k in recipe.derived if k not in held]
    if missing:
        raise ValueError(
            f"recipe {recipe.name} trains on derived copies {missing}, but no domain's samples "
            f"hold any (make them with citf data samples "
            f"{' '.join('--' + DERIVED_FLAGS.get(k, k) for k in missing)})"
        )
    if recipe.reuses_run:
        _check_reused_run(Path(recipe.model), domains, folds)
    for member in recipe.members:
        _check_reused_run(Path(member), domains, folds)
    if recipe.trained and recipe.select == "best" and protocol.folds < 3:
        raise ValueError("select 'best' holds out an inner fold: it needs at least 3 folds")
    extra = [Path(e) for s in recipe.stages for e in s.data if e != REAL]
    for folder in extra:
        if not folder.is_dir():
            raise ValueError(f"recipe {recipe.name}: samples folder {folder} does not exist")
    manifest = read_manifests([*(f for d in protocol.domains for f in d.samples), *extra])
    return domains, manifest


def _check_reused_run(run_dir: Path, domains: list[DomainData], folds: list[int]) -> None:
    """A run's fold models score only the folds they were held out of: its folds must be
    this protocol's, group for group, and every fold asked must have its model."""
    try:
        report = json.loads((run_dir / REPORT_FILE).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"run {run_dir}: no readable {REPORT_FILE}: {exc}") from None
    theirs = report.get("fold_groups", {})
    for d in domains:
        ours = {str(i): sorted(g) for i, g in d.groups_of_fold.items()}
        if {i: sorted(g) for i, g in theirs.get(d.name, {}).items()} != ours:
            raise ValueError(
                f"run {run_dir}: its {d.name} folds are not this protocol's (other recordings "
                "or another k): its models would score windows they trained on"
            )
    for fold in folds:
        try:
            run_checkpoint(run_dir, fold)
        except FileNotFoundError as exc:
            raise ValueError(str(exc)) from None


def _fold_worker(
    protocol: Protocol,
    recipe: Recipe,
    fold: int,
    out_dir: Path,
    threads: int,
    manifest: dict[str, Any],
    rescore: bool = False,
    drop_frames: int = 0,
) -> Path:
    import torch

    from citf_core.runtime import limit_blas_threads

    limit_blas_threads(threads)
    torch.set_num_threads(threads)
    domains = [load_domain(d, protocol.folds) for d in protocol.domains]
    return run_fold(protocol, recipe, domains, fold, out_dir, manifest, rescore, drop_frames)


def run_cv(
    protocol: Protocol,
    recipe: Recipe,
    out_dir: Path,
    folds: list[int] | None = None,
    jobs: int = 1,
    threads: int = 1,
    rescore: bool = False,
    drop_frames: int = 0,
) -> dict[str, Any]:
    """Cross-validate ``recipe``; returns the report (also ``out_dir/cv.json``).

    folds: the test folds to run (all by default; fewer for quick screening). jobs: folds
    run at once, each in its own process with ``threads`` torch threads (one process with
    ``threads`` when jobs is 1; a stage's own ``threads`` applies while it trains).
    Resumable: folds with a result and stages marked done are not run again; ``rescore``
    scores the folds' finished checkpoints again (metrics added since), training nothing
    that is done. ``drop_frames`` k > 0 scores every model, CV included, on windows
    whose history lost frames t-8 ... t-(7+k) (the paper's missing-data sets).
    """
    folds = list(range(protocol.folds)) if folds is None else folds
    if drop_frames and drop_frames not in DROP_CHOICES:
        raise ValueError(f"drop_frames must be one of {DROP_CHOICES}, got {drop_frames}")
    domains, manifest = _check(protocol, recipe, folds)
    start = time.monotonic()
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / RUN_RECIPE_FILE).write_text(json.dumps(recipe.to_dict(), indent=2) + "\n")
    if recipe.trained:  # stages that use no fold data run once, before the folds
        train_stages(recipe, domains, None, protocol.folds, out_dir, manifest)
    if jobs <= 1:
        import torch

        torch.set_num_threads(threads)
        for fold in folds:
            run_fold(protocol, recipe, domains, fold, out_dir, manifest, rescore, drop_frames)
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            futures = [
                pool.submit(
                    _fold_worker,
                    *(protocol, recipe, f, out_dir, threads, manifest, rescore, drop_frames),
                )
                for f in folds
            ]
            for future in futures:
                future.result()
    groups = {d.name: d.groups_of_fold for d in domains}
    report = cv_report(protocol, recipe, out_dir, folds, groups, time.monotonic() - start)
    report["drop_frames"] = drop_frames
    (out_dir / REPORT_FILE).write_text(json.dumps(report, indent=2) + "\n")
    return report


def train_final(protocol: Protocol, recipe: Recipe, out_dir: Path) -> Path:
    """Train ``recipe`` on every fold of every domain (its shared stages reused from a
    cross-validation in ``out_dir``) and return the last checkpoint: the model the
    cross-validation judged, trained on all the data."""
    if not recipe.trained:
        raise ValueError(f"recipe {recipe.name} trains nothing: there is no final model")
    domains, manifest = _check(protocol, recipe, list(range(protocol.folds)))
    out_dir.mkdir(parents=True, exist_ok=True)
    chosen = train_stages(recipe, domains, None, protocol.folds, out_dir, manifest, final=True)
    assert chosen is not None  # a trained recipe has a stage
    return chosen
