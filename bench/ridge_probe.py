"""How much of constant velocity's error a ridge regression on simple history features
removes, cross-validated like ``citf cv`` (5 folds of recording groups, originals only).

    .venv/bin/python bench/ridge_probe.py highway|urban [--features own|neighbours]
                                         [--penalty 3000] [--axis both|along|across]

A probe of what the data allow, not a model the project ships: the target's own v and a
over the 3 s of history (``own``), plus its 8 neighbours' position and velocity now
(``neighbours``), standardised; one ridge fit per future step and axis on the residual
to p + v t in the target's frame, with no intercept. Prints RMSE at 1-5 s against CV's on
the same windows, pooled and per fold. Needs ``make cv-data``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from citf_core.data.derived import is_derived
from citf_core.evaluation.folds import assign_folds, recording_group
from citf_core.sampling.shards import load_all_splits

DOMAINS = {
    "highway": ("data/cv/us101", r"US101-(\d+)_"),
    "urban": ("data/cv/lankershim", r"Lanker-2_(\d+)_"),
}
AXES = {"both": [0, 1], "along": [0], "across": [1]}
STEPS = (4, 9, 14, 19, 24)  # 1-5 s at 5 Hz


def windows(domain: str) -> dict[str, np.ndarray]:
    """The domain's original (not mirrored) windows: arrays and each window's fold."""
    path, regex = DOMAINS[domain]
    s = load_all_splits(Path(path))
    rec = np.array([str(r) for r in s.recording])
    keep = np.array([not is_derived(r) for r in rec])
    t = {k: v.numpy()[keep] for k, v in s.tensors.items()}
    group = np.array([recording_group(r, regex) for r in rec[keep]])
    fold_of = assign_folds(set(group.tolist()), 5)
    return {**t, "fold": np.array([fold_of[g] for g in group])}


def features(w: dict[str, np.ndarray], which: str) -> np.ndarray:
    """(W, D) standardised features of each window."""
    k, am, hm = w["kinematics"], w["agent_mask"], w["history_mask"]
    n = k.shape[0]
    parts = [(k[:, 0, :, 2:6] * hm[:, 0, :, None]).reshape(n, -1)]
    if which == "neighbours":
        seen = am[:, 1:] & hm[:, 1:, -1]
        parts += [(k[:, 1:, -1, :4] * seen[..., None]).reshape(n, -1), seen.astype(float)]
    x = np.concatenate(parts, axis=1)
    return (x - x.mean(0)) / (x.std(0) + 1e-6)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("domain", choices=sorted(DOMAINS))
    p.add_argument("--features", choices=["own", "neighbours"], default="own")
    p.add_argument("--penalty", type=float, default=3000.0)
    p.add_argument("--axis", choices=sorted(AXES), default="both")
    args = p.parse_args()
    w = windows(args.domain)
    x, fut, mask, fold = features(w, args.features), w["future_xy_m"], w["future_mask"], w["fold"]
    now = w["kinematics"][:, 0, -1]
    t_s = np.arange(1, fut.shape[1] + 1) * 0.2
    resid = fut - (now[:, None, 0:2] + now[:, None, 2:4] * t_s[None, :, None])
    axes = AXES[args.axis]
    err = np.zeros((5, 2, fut.shape[1]))  # fold, (ridge, CV), step
    for f in range(5):
        train, test = fold != f, fold == f
        for j in range(fut.shape[1]):
            rows = train & mask[:, j]
            a = x[rows]
            w_j = np.linalg.solve(a.T @ a + args.penalty * np.eye(a.shape[1]), a.T @ resid[rows, j])
            left = resid[test, j] - x[test] @ w_j
            seen = mask[test, j]
            err[f, 0, j] = (left[:, axes] ** 2).sum(-1)[seen].sum()
            err[f, 1, j] = (resid[test, j][:, axes] ** 2).sum(-1)[seen].sum()
    pooled = err.sum(0)
    cells = [f"{np.sqrt(pooled[0, s] / pooled[1, s]):.3f}" for s in STEPS]
    print(f"{args.domain}, {args.features}, penalty {args.penalty:g}, {args.axis}: ridge / CV "
          f"RMSE at 1-5 s {' / '.join(cells)}")  # fmt: skip
    for f in range(5):
        cells = [f"{np.sqrt(err[f, 0, s] / err[f, 1, s]):.3f}" for s in STEPS]
        print(f"  fold {f}: {' / '.join(cells)}")


if __name__ == "__main__":
    main()
