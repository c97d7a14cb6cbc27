"""Held-out accuracy of a cross-validated recipe on altered copies of a domain's scenes:
fewer vehicles (what a vehicle's own sensors see of a dense scene) or smoothed tracks
(what a tracker's filter hands on), against constant velocity on the same windows.

    .venv/bin/python bench/transfer_probe.py RUN_DIR [--domain highway|urban]
                     [--variant none|sparse|smooth] [--keep 0.25] [--stride 5]

RUN_DIR is a ``citf cv`` run with all five folds: each window is scored by the fold model
that never saw its recording group, as in ``citf cv``. ``sparse`` keeps each vehicle of a
recording with probability ``--keep`` (seed 0); ``smooth`` replaces every track of at
least 2 s by a Savitzky-Golay fit (2 s window, quadratic) with v and a its derivatives.
Features are recomputed on the altered scenes by ``citf data samples``. Prints RMSE at
1-5 s of the recipe and CV and their ratio, pooled over the folds. Needs ``make cv-data``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from scipy.signal import savgol_filter

from citf_core.evaluation.folds import assign_folds, recording_group
from citf_core.evaluation.run import load_any_model
from citf_core.model.inputs import predict, wants_scene
from citf_core.sampling.shards import load_split

DOMAINS = {"highway": ("us101", r"US101-(\d+)_"), "urban": ("lankershim", r"Lanker-2_(\d+)_")}
STEPS = (4, 9, 14, 19, 24)  # 1-5 s at 5 Hz
DT_S = 0.1  # the tables' rate


def smooth(table: pd.DataFrame, window: int = 21) -> pd.DataFrame:
    """Every track of at least ``window`` rows refitted; v, a and heading from the fit."""
    out = table.sort_values(["recording", "vehicle_id", "t"]).copy()
    for _, rows in out.groupby(["recording", "vehicle_id"], sort=False).groups.items():
        if len(rows) < window:
            continue
        for axis in ("x", "y"):
            raw = out.loc[rows, axis].to_numpy()
            out.loc[rows, axis] = savgol_filter(raw, window, 2)
            out.loc[rows, f"v{axis}"] = savgol_filter(raw, window, 2, deriv=1, delta=DT_S)
            out.loc[rows, f"a{axis}"] = savgol_filter(raw, window, 2, deriv=2, delta=DT_S)
        v = out.loc[rows, ["vx", "vy"]].to_numpy()
        moving = np.hypot(v[:, 0], v[:, 1]) > 1.0
        heading = out.loc[rows, "heading"].to_numpy()
        out.loc[rows, "heading"] = np.where(moving, np.arctan2(v[:, 1], v[:, 0]), heading)
    return out


def sparse(table: pd.DataFrame, keep: float) -> pd.DataFrame:
    """Each (recording, vehicle) kept with probability ``keep``."""
    tracks = table[["recording", "vehicle_id"]].drop_duplicates()
    chosen = tracks[np.random.default_rng(0).random(len(tracks)) < keep]
    return table.merge(chosen, on=["recording", "vehicle_id"])


def samples(domain: str, variant: str, keep: float, stride: int) -> Path:
    """The variant's samples folder under runs/probe (made once)."""
    name, regex = DOMAINS[domain]
    out = Path("runs/probe") / f"{name}-{variant}-{keep}-{stride}"
    if (out / "manifest.json").exists():
        return out
    table = pd.read_parquet(f"data/{name}.parquet")
    if variant == "smooth":
        table = smooth(table)
    elif variant == "sparse":
        table = sparse(table, keep)
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.with_suffix(".parquet")
    table.to_parquet(path)
    cmd = [sys.executable, "-m", "citf_cli", "data", "samples", str(path), "--out", str(out),
           "--stride", str(stride), "--split-by", "none", "--group-regex", regex,
           "--no-progress"]  # fmt: skip
    subprocess.run(cmd, check=True)
    return out


@torch.no_grad()
def squared_errors(spec: str, data: Path, rows: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Summed squared error of the most probable mode and points at each of STEPS."""
    model = load_any_model(spec).module
    split = load_split(data, "train")
    sq, n = np.zeros(len(STEPS)), np.zeros(len(STEPS))
    for start in range(0, len(rows), 512):
        batch = split.batch_for(rows[start : start + 512], wants_scene(model))
        p = predict(model, batch)
        best = p.mu_m[torch.arange(p.mu_m.shape[0]), p.mode_prob.argmax(1)]
        assert batch.future_xy_m is not None and batch.future_mask is not None
        err = (best - batch.future_xy_m).pow(2).sum(-1)[:, STEPS]
        seen = batch.future_mask[:, STEPS]
        sq += (err * seen).sum(0).numpy()
        n += seen.sum(0).numpy()
    return sq, n


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("run", type=Path)
    p.add_argument("--domain", choices=sorted(DOMAINS), default="highway")
    p.add_argument("--variant", choices=["none", "sparse", "smooth"], default="sparse")
    p.add_argument("--keep", type=float, default=0.25)
    p.add_argument("--stride", type=int, default=5)
    args = p.parse_args()
    torch.set_num_threads(1)
    data = samples(args.domain, args.variant, args.keep, args.stride)
    regex = DOMAINS[args.domain][1]
    recording = load_split(data, "train").recording
    group = np.array([recording_group(str(r), regex) for r in recording])
    fold_of = assign_folds(set(group.tolist()), 5)
    fold = np.array([fold_of[g] for g in group])
    total = {"model": np.zeros((2, len(STEPS))), "cv": np.zeros((2, len(STEPS)))}
    for f in range(5):
        rows = torch.from_numpy(np.flatnonzero(fold == f))
        best = sorted((args.run / f"fold-{f}").glob("stage-*"))[-1] / "best.pt"  # last stage
        for key, spec in (("model", str(best)), ("cv", "cv")):
            total[key] += np.stack(squared_errors(spec, data, rows))
    rmse = {k: np.sqrt(v[0] / v[1]) for k, v in total.items()}
    print(f"{args.run} on {args.domain} ({args.variant}, {len(fold)} windows), 1-5 s:")
    print("  points " + " / ".join(f"{int(x)}" for x in total["cv"][1]))
    for key in ("model", "cv"):
        print(f"  {key:5s} RMSE " + " / ".join(f"{x:.2f}" for x in rmse[key]))
    print("  ratio " + " / ".join(f"{x:.3f}" for x in rmse["model"] / rmse["cv"]))


if __name__ == "__main__":
    main()
