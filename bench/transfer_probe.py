"""Held-out accuracy of a cross-validated recipe on altered copies of a domain's scenes:
fewer vehicles (what a vehicle's own sensors see of a dense scene) or smoothed tracks
(what a tracker's filter hands on), against constant velocity on the same windows.

    .venv/bin/python bench/transfer_probe.py RUN_DIR [--domain highway|urban]
                     [--variant none|thin|smooth] [--keep 0.25] [--stride 5]
                     [--protocol configs/cv/protocol.json]

RUN_DIR is a ``citf cv`` run of the protocol with all its folds: each window is scored by
the fold model that never saw its recording group, with the statistics and the paired
bootstrap over recording groups of ``citf cv --compare``. ``thin`` keeps each vehicle of
a recording with probability ``--keep``, ``smooth`` refits every track of at least 2 s
(the same copies as ``citf data samples --thin/--smooth``, ``citf_core.data.augment``).
Features are recomputed on the altered scenes by ``citf data samples``. Prints the points
and the recipe's RMSE at 1-5 s and ADE over CV's, with intervals. Needs ``make cv-data``
(the domain's canonical table ``data/NAME.parquet``, NAME its samples folder's name).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from citf_core.crossval.data import subset
from citf_core.crossval.protocol import Domain, Protocol
from citf_core.crossval.report import by_group
from citf_core.data.augment import smooth_table, thin_table
from citf_core.evaluation.accumulate import batch_target_stats
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts
from citf_core.evaluation.folds import assign_folds, recording_group
from citf_core.evaluation.run import load_any_model
from citf_core.model.inputs import wants_scene
from citf_core.reporting.cv_tables import interval_text
from citf_core.sampling.shards import SampleTensors, load_split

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


def window_stats(spec: str, windows: SampleTensors) -> np.ndarray:
    """Per-window statistics (W, S) of a model or physics baseline, as ``citf cv`` keeps."""
    model = load_any_model(spec).module
    scene = wants_scene(model)
    batches = (windows.batch_for(slice(i, i + BATCH), scene) for i in range(0, len(windows), BATCH))
    return batch_target_stats(model, batches)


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
    for f in range(protocol.folds):
        rows = np.flatnonzero(fold == f)
        windows = subset(split, rows)
        last_stage = sorted((args.run / f"fold-{f}").glob("stage-*"))[-1]
        model_stats.append(window_stats(str(last_stage / "best.pt"), windows))
        cv_stats.append(window_stats("cv", windows))
        scored.append(names[rows])
    recordings = np.concatenate(scored)
    groups, model = by_group(recordings, np.concatenate(model_stats), domain.group_regex)
    _, cv = by_group(recordings, np.concatenate(cv_stats), domain.group_regex)
    counts = draw_counts(len(groups), protocol.draws, protocol.seed)
    report = bootstrap_report(model, counts, protocol.level, reference=cv)
    ratio, points = report["ratio_to_reference"], report["points_at_horizon"]
    shown = " / ".join(f"{points[h]:,}" for h in points)
    print(f"{args.run} on {args.domain} ({args.variant}): {len(names)} windows, "
          f"{len(groups)} groups, points {shown}")  # fmt: skip
    rmse = " / ".join(interval_text(ratio["rmse_m"][h], 3) for h in sorted(ratio["rmse_m"]))
    print(f"  over CV: RMSE 1-5 s {rmse}, ADE {interval_text(ratio['ade_m'], 3)}")


if __name__ == "__main__":
    main()
