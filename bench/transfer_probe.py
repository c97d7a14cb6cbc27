"""Held-out accuracy of a cross-validated recipe on altered copies of a domain's scenes:
fewer vehicles (what a vehicle's own sensors see of a dense scene) or smoothed tracks
(what a tracker's filter hands on), against constant velocity on the same windows.

    .venv/bin/python bench/transfer_probe.py RUN_DIR [--domain highway|urban]
                     [--variant none|thin|smooth] [--keep 0.25] [--stride 5]
                     [--protocol configs/cv/protocol.json] [--folds 1,3]
                     [--point top|true|mean]

RUN_DIR is a ``citf cv`` run of the protocol (all its folds, or those of ``--folds``):
each window is scored by the fold model that never saw its recording group, with the
statistics and the paired
bootstrap over recording groups of ``citf cv --compare``. ``thin`` keeps each vehicle of
a recording with probability ``--keep``, ``smooth`` refits every track of at least 2 s
(the same copies as ``citf data samples --thin/--smooth``, ``citf_core.data.augment``).
Features are recomputed on the altered scenes by ``citf data samples``. Prints the points
and the recipe's RMSE at 1-5 s and ADE over CV's, with intervals. Needs ``make cv-data``
(the domain's canonical table ``data/NAME.parquet``, NAME its samples folder's name).

``--point`` says which point of each prediction is scored: ``top`` the most probable mode
(the protocol's), ``true`` the mode of the maneuver that happened (what a perfect maneuver
classifier would score with the same trajectories), ``mean`` the mixture's mean; ``--folds``
scores the windows of those folds only (a screening run's).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import cast

import numpy as np
import pandas as pd
import torch
from torch import Tensor

from citf_core.batch import Batch
from citf_core.crossval.data import subset
from citf_core.crossval.protocol import Domain, Protocol
from citf_core.crossval.report import by_group
from citf_core.data.augment import smooth_table, thin_table
from citf_core.evaluation.accumulate import target_stats
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts
from citf_core.evaluation.folds import assign_folds, recording_group
from citf_core.evaluation.run import load_any_model
from citf_core.model.inputs import predict, wants_scene
from citf_core.model.prediction import MODE_NAMES, Prediction
from citf_core.reporting.cv_tables import interval_text
from citf_core.sampling.shards import SampleTensors, load_split
from citf_core.scene import SceneBatch

BATCH = 512


def samples(domain: Domain, variant: str, keep: float, stride: int) -> Path:
    """The variant's samples folder under runs/probe (made once)."""
    name = domain.samples[0].name
    out = Path("runs/probe") / f"{name}-{variant}-{keep}-{stride}"
    if (out / "manifest.json").exists():
        return out
    table = pd.read_parquet(f"data/{name}.parquet")
    if variant == "smooth":
        table = smooth_table(table)
    elif variant == "thin":
        table = thin_table(table, keep)
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.with_suffix(".parquet")
    table.to_parquet(path)
    cmd = [sys.executable, "-m", "citf_cli", "data", "samples", str(path), "--out", str(out),
           "--stride", str(stride), "--split-by", "none", "--group-regex", domain.group_regex,
           "--no-progress"]  # fmt: skip
    subprocess.run(cmd, check=True)
    return out


def labels(batch: Batch | SceneBatch) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """A labelled batch's future_xy_m, future_mask, lateral, longitudinal."""
    got = (batch.future_xy_m, batch.future_mask, batch.lateral, batch.longitudinal)
    if any(t is None for t in got):
        raise ValueError("the probe's windows carry their futures and labels")
    return cast(tuple[Tensor, Tensor, Tensor, Tensor], got)


def scored_point(pred: Prediction, lateral: Tensor, longitudinal: Tensor, point: str) -> Prediction:
    """``pred`` with the point to score as its most probable mode (see ``--point``)."""
    if point == "top":
        return pred
    rows = torch.arange(pred.mu_m.shape[0])
    if point == "true":
        if pred.n_modes != len(MODE_NAMES):
            raise ValueError(f"--point true needs the {len(MODE_NAMES)} maneuver modes")
        chosen = 3 * lateral + longitudinal  # the decoder's mode index
        one_hot = torch.nn.functional.one_hot(chosen, pred.n_modes)
        return replace(pred, mode_prob=one_hot.to(pred.mu_m))
    mu = pred.mu_m.clone()
    mu[rows, pred.mode_prob.argmax(1)] = (pred.mode_prob[:, :, None, None] * pred.mu_m).sum(1)
    return replace(pred, mu_m=mu)


def window_stats(spec: str, windows: SampleTensors, point: str = "top") -> np.ndarray:
    """Per-window statistics (W, S) of a model or physics baseline, as ``citf cv`` keeps."""
    model = load_any_model(spec).module.eval()
    scene = wants_scene(model)
    rows = []
    for i in range(0, len(windows), BATCH):
        b = windows.batch_for(slice(i, i + BATCH), scene)
        future_xy_m, future_mask, lateral, longitudinal = labels(b)
        with torch.no_grad():
            pred = scored_point(predict(model, b), lateral, longitudinal, point)
        rows.append(target_stats(pred, future_xy_m, future_mask, lateral, longitudinal))
    return np.concatenate(rows)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("run", type=Path)
    p.add_argument("--domain", default="highway")
    p.add_argument("--variant", choices=["none", "thin", "smooth"], default="thin")
    p.add_argument("--keep", type=float, default=0.25)
    p.add_argument("--stride", type=int, default=5)
    p.add_argument("--protocol", type=Path, default=Path("configs/cv/protocol.json"))
    p.add_argument("--folds", default=None, help="comma-separated folds (default: all)")
    p.add_argument("--point", choices=["top", "true", "mean"], default="top")
    args = p.parse_args()
    torch.set_num_threads(1)
    protocol = Protocol.from_file(args.protocol)
    domain = next(d for d in protocol.domains if d.name == args.domain)
    split = load_split(samples(domain, args.variant, args.keep, args.stride), "train")
    names = np.array([str(r) for r in split.recording])
    group = [recording_group(n, domain.group_regex) for n in names]
    fold_of = assign_folds(set(group), protocol.folds)
    fold = np.array([fold_of[g] for g in group])
    model_stats, cv_stats, scored = [], [], []
    folds = range(protocol.folds) if args.folds is None else map(int, args.folds.split(","))
    for f in folds:
        rows = np.flatnonzero(fold == f)
        windows = subset(split, rows)
        last_stage = sorted((args.run / f"fold-{f}").glob("stage-*"))[-1]
        model_stats.append(window_stats(str(last_stage / "best.pt"), windows, args.point))
        cv_stats.append(window_stats("cv", windows))
        scored.append(names[rows])
    recordings = np.concatenate(scored)
    groups, model = by_group(recordings, np.concatenate(model_stats), domain.group_regex)
    _, cv = by_group(recordings, np.concatenate(cv_stats), domain.group_regex)
    counts = draw_counts(len(groups), protocol.draws, protocol.seed)
    report = bootstrap_report(model, counts, protocol.level, reference=cv)
    ratio, points = report["ratio_to_reference"], report["points_at_horizon"]
    shown = " / ".join(f"{points[h]:,}" for h in points)
    print(f"{args.run} on {args.domain} ({args.variant}, {args.point}): {len(recordings)} windows, "
          f"{len(groups)} groups, points {shown}")  # fmt: skip
    rmse = " / ".join(interval_text(ratio["rmse_m"][h], 3) for h in sorted(ratio["rmse_m"]))
    print(f"  over CV: RMSE 1-5 s {rmse}, ADE {interval_text(ratio['ade_m'], 3)}")


if __name__ == "__main__":
    main()
