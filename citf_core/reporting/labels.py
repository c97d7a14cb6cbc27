"""A figure of maneuver labels along real tracks: where each window's label changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from citf_core.batch import LATERAL_MANEUVERS
from citf_core.sampling.shards import SampleTensors

LABEL_COLOURS = {"keep": "0.6", "left": "tab:blue", "right": "tab:red"}


def pick_tracks(samples: SampleTensors, recording: str, count: int) -> list[int]:
    """Up to ``count`` vehicle ids of ``recording``: those with a turn or lane change first
    (most non-keep windows), then the longest others."""
    in_rec = samples.recording == recording
    if not in_rec.any():
        raise ValueError(f"no samples of recording {recording!r}")
    ids = samples.tensors["vehicle_id"].numpy()[in_rec]
    lateral = samples.tensors["lateral"].numpy()[in_rec]
    vehicles = np.unique(ids)
    moving = [
        (int((lateral[ids == v] != 0).sum()), int((ids == v).sum()), int(v)) for v in vehicles
    ]
    moving.sort(reverse=True)
    return [v for _, _, v in moving[:count]]


def labelled_tracks_figure(
    samples: SampleTensors, recording: str, out: Path, count: int = 8
) -> Path:
    """World-frame positions of each window's target at its current time, coloured by its
    lateral label, for ``count`` vehicles of ``recording`` (an arrow at each track's end)."""
    from citf_core.reporting.figures import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    origin = samples.tensors["origin_xy_m"].numpy()
    ids = samples.tensors["vehicle_id"].numpy()
    t_s = samples.tensors["t_s"].numpy()
    lateral = samples.tensors["lateral"].numpy()
    in_rec = samples.recording == recording
    for v in pick_tracks(samples, recording, count):
        rows = np.flatnonzero(in_rec & (ids == v))
        rows = rows[np.argsort(t_s[rows])]
        xy = origin[rows]
        ax.plot(xy[:, 0], xy[:, 1], color="0.85", linewidth=3, zorder=1)
        for k, name in enumerate(LATERAL_MANEUVERS):
            sel = lateral[rows] == k
            ax.scatter(xy[sel, 0], xy[sel, 1], s=9, color=LABEL_COLOURS[name], zorder=2)
        if len(xy) > 1:
            ax.annotate("", xy=xy[-1], xytext=xy[-2], arrowprops={"arrowstyle": "->"})
        ax.text(xy[0, 0], xy[0, 1], str(v), fontsize=7)
    for name, colour in LABEL_COLOURS.items():
        ax.scatter([], [], color=colour, label=name)
    ax.set_aspect("equal")
    ax.set_title(f"{recording}: lateral label of each window (0.2 s apart)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
