"""Where the chosen neighbours of each target sit, per samples folder (docs/data.md).

    .venv/bin/python bench/neighbour_reach.py SAMPLES [SAMPLES ...] [--shard 0]
                                               [--lane-m 1.8]

For each folder (``citf data samples`` output), over the targets of one training shard,
in each target's frame at the current step: the neighbour slots used, the share of those
ahead of the target, how many are ahead in its lane (|y| < lane_m), and the farthest of
those (0 m for a target with none, which pulls the mean down). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def reach(shard: Path, lane_m: float) -> tuple[float, float, float, float]:
    """(slots used, share ahead, ahead in the lane, farthest of those m), target means."""
    with np.load(shard) as z:
        used = z["agent_mask"][:, 1:]  # (B, K)
        xy_m = z["kinematics"][:, 1:, -1, 0:2]  # (B, K, 2): x forward, y left
    ahead = used & (xy_m[..., 0] > 0)
    in_lane = ahead & (np.abs(xy_m[..., 1]) < lane_m)
    farthest_m = np.where(in_lane, xy_m[..., 0], 0.0).max(axis=1)
    return (
        float(used.sum(1).mean()),
        float(ahead.sum() / max(used.sum(), 1)),
        float(in_lane.sum(1).mean()),
        float(farthest_m.mean()),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("samples", type=Path, nargs="+")
    parser.add_argument("--shard", type=int, default=0, help="training shard index")
    parser.add_argument("--lane-m", type=float, default=1.8, help="half a lane's width")
    args = parser.parse_args()
    print("| samples | slots used | ahead | ahead in its lane | the farthest of those |")
    print("|---|---:|---:|---:|---:|")
    for folder in args.samples:
        shard = folder / "train" / f"shard-{args.shard:05d}.npz"
        if not shard.is_file():
            raise SystemExit(f"{shard}: no such shard")
        used, ahead, in_lane, farthest_m = reach(shard, args.lane_m)
        print(f"| {folder} | {used:.2f} | {ahead:.0%} | {in_lane:.2f} | {farthest_m:.1f} m |")


if __name__ == "__main__":
    main()
