"""Held-out accuracy on young tracks (seen for less than the 3 s history): what a model
trained on the short-history windows gives the targets the service otherwise answers with
its kinematic (constant-velocity) path.

    .venv/bin/python bench/young_tracks.py RUN_DIR [RUN_DIR ...]
                     [--protocol configs/cv/protocol-aug-short.json] [--folds 1,3]

Each RUN_DIR is a ``citf cv`` run of the protocol (all its folds, or those of ``--folds``).
The windows are the protocol's short-history copies (``~short``, docs/data.md), which
``citf cv`` trains on and never scores; here each is scored by the fold model that never
saw its recording group, against constant velocity on the same windows, with the paired
bootstrap over recording groups of ``citf cv --compare``. Prints per domain the points at
1-5 s, CV's RMSE and each run's RMSE at 1-5 s and ADE over CV's, with intervals.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from citf_core.crossval.data import load_domain, read_manifests, subset
from citf_core.crossval.fold import per_recording, run_model, window_stats
from citf_core.crossval.protocol import Protocol
from citf_core.crossval.report import by_group
from citf_core.evaluation.bootstrap import bootstrap_report, draw_counts
from citf_core.model import build_model
from citf_core.reporting.cv_tables import interval_text


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("runs", type=Path, nargs="+")
    p.add_argument("--protocol", type=Path, default=Path("configs/cv/protocol-aug-short.json"))
    p.add_argument("--folds", default=None, help="comma-separated folds (default: all)")
    args = p.parse_args()
    torch.set_num_threads(1)
    protocol = Protocol.from_file(args.protocol)
    folds = range(protocol.folds) if args.folds is None else [int(f) for f in args.folds.split(",")]
    cv = build_model("cv")
    dt_s = float(read_manifests(protocol.domains[0].samples)["sampler"]["dt_s"])
    for spec in protocol.domains:
        domain = load_domain(spec, protocol.folds)
        names, cv_sums, run_sums = [], [], {r: [] for r in args.runs}
        for f in folds:
            young = np.flatnonzero((domain.fold == f) & (domain.derived == "short"))
            if not young.size:
                raise SystemExit(f"{args.protocol}: domain {spec.name} has no short windows")
            test = subset(domain.samples, young)
            recordings, sums = per_recording(window_stats(cv, test, dt_s, 0), test.recording)
            names.append(recordings)
            cv_sums.append(sums)
            for run in args.runs:
                stats = window_stats(run_model(run, f), test, dt_s, 0)
                run_sums[run].append(per_recording(stats, test.recording)[1])
        all_names = np.concatenate(names)
        groups, ref = by_group(all_names, np.concatenate(cv_sums), spec.group_regex)
        counts = draw_counts(len(groups), protocol.draws, protocol.seed)
        cv_report = bootstrap_report(ref, counts, protocol.level)
        points = cv_report["points_at_horizon"]
        cv_rmse = " / ".join(interval_text(v, 2) for v in cv_report["metrics"]["rmse_m"].values())
        print(f"{spec.name}: young tracks of folds {list(folds)}, {len(groups)} groups, "
              f"points {' / '.join(f'{n:,}' for n in points.values())}")  # fmt: skip
        print(f"  CV RMSE 1-5 s {cv_rmse} m")
        for run in args.runs:
            _, stats = by_group(all_names, np.concatenate(run_sums[run]), spec.group_regex)
            ratio = bootstrap_report(stats, counts, protocol.level, reference=ref)
            r = ratio["ratio_to_reference"]
            rmse = " / ".join(interval_text(r["rmse_m"][h], 3) for h in r["rmse_m"])
            print(f"  {run} over CV: RMSE 1-5 s {rmse}, ADE {interval_text(r['ade_m'], 3)}")


if __name__ == "__main__":
    main()
