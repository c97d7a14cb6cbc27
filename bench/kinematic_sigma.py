"""Calibrate the kinematic fallback's spread from constant velocity's errors on real windows.

    .venv/bin/python -P bench/kinematic_sigma.py data/cv/us101 data/cv/lankershim [--every 2]

For every window of the sample folders (every ``--every``-th shard), constant velocity is
extrapolated from the target's current state, twice: with the data's velocity, and with
the backward difference of the last two grid positions (the velocity the service derives
for a young track). The errors are split along and across the current direction of
motion. Prints, per horizon, the RMS error of each, the larger of the two per axis (what
``citf_core.model.kinematic.KinematicSigma`` holds), the points counted, the fitted
coefficients and the share of true positions inside the fitted 1-sigma and 2-sigma
ellipses.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from citf_core.model.kinematic import (
    ctrv_paths,
    fit_sigma,
    heading_frame_errors,
    turn_rate_radps,
)

KEYS = ("kinematics", "history_mask", "future_xy_m", "future_mask")


def _windows(folder: Path, every: int) -> dict[str, np.ndarray]:
    files = sorted(folder.glob("*/shard-*.npz"))[::every]
    parts: dict[str, list[np.ndarray]] = {k: [] for k in KEYS}
    for file in files:
        with np.load(file) as z:
            for k in KEYS:
                parts[k].append(z[k][:, 0] if k in ("kinematics", "history_mask") else z[k])
    return {k: np.concatenate(v) for k, v in parts.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--every", type=int, default=1, help="every n-th shard")
    parser.add_argument("--dt-s", type=float, default=0.2)
    args = parser.parse_args()
    w = [_windows(f, args.every) for f in args.folders]
    kin = np.concatenate([x["kinematics"] for x in w])  # (B, H, 6) target frame
    hmask = np.concatenate([x["history_mask"] for x in w])
    future = np.concatenate([x["future_xy_m"] for x in w]).astype(np.float64)
    fmask = np.concatenate([x["future_mask"] for x in w])
    keep = hmask[:, -1] & hmask[:, -2]
    kin, future, fmask = kin[keep].astype(np.float64), future[keep], fmask[keep]
    hmask_kept = hmask[keep]
    f = future.shape[1]
    t_s = np.arange(1, f + 1) * args.dt_s
    pos = kin[:, -1, 0:2]
    differenced = (kin[:, -1, 0:2] - kin[:, -2, 0:2]) / args.dt_s
    rms = []
    for name, vel in (("data velocity", kin[:, -1, 2:4]), ("differenced", differenced)):
        pred = pos[:, None] + vel[:, None] * t_s[None, :, None]
        along, across = heading_frame_errors(pred, future, vel)
        r = _rms(along, fmask), _rms(across, fmask)
        rms.append(r)
        print(name, "RMS along / across at 1..5 s:", _at_seconds(r, args.dt_s))
    along_m = np.maximum(rms[0][0], rms[1][0])
    across_m = np.maximum(rms[0][1], rms[1][1])
    print("points per horizon:", fmask.sum(axis=0)[4::5].tolist(), "of", len(fmask), "windows")
    sigma = fit_sigma(t_s, along_m, across_m)
    print("fit:", sigma)
    fa, fc = sigma.along_across_m(t_s)
    print("fit at 1..5 s:", _at_seconds((fa, fc), args.dt_s))
    pred = pos[:, None] + kin[:, -1, None, 2:4] * t_s[None, :, None]
    along, across = heading_frame_errors(pred, future, kin[:, -1, 2:4])
    d2 = (along / fa) ** 2 + (across / fc) ** 2
    rate = turn_rate_radps(kin[:, -6:, 2:4], hmask_kept[:, -6:], args.dt_s)
    paths = ctrv_paths(pos, kin[:, -1, 2:4], rate, np.zeros(len(pos)), t_s, sigma)
    along_t, across_t = heading_frame_errors(paths.xy_m, future, kin[:, -1, 2:4])
    print(
        "CTRV RMS along / across at 1..5 s:",
        _at_seconds((_rms(along_t, fmask), _rms(across_t, fmask)), args.dt_s),
    )
    for k in (1, 2):
        inside = ((d2 <= k * k) & fmask).sum(axis=0) / fmask.sum(axis=0)
        print(f"inside {k} sigma at 1..5 s:", np.round(inside[4::5], 3).tolist())


def _rms(err: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return np.sqrt((np.where(mask, err, 0.0) ** 2).sum(axis=0) / mask.sum(axis=0).clip(min=1))


def _at_seconds(pair: tuple[np.ndarray, np.ndarray], dt_s: float) -> list[tuple[float, float]]:
    step = round(1.0 / dt_s)
    return [
        (round(float(a), 2), round(float(c), 2))
        for a, c in zip(*(p[step - 1 :: step] for p in pair), strict=True)
    ]


if __name__ == "__main__":
    main()
