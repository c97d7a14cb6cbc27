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


def _road_axes(xy_m: np.ndarray) -> np.ndarray:
    """(2, 2) rows: the main direction of travel and its left normal (principal axis)."""
    centred = xy_m - xy_m.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    along = vt[0]
    return np.array([along, [-along[1], along[0]]])


def labelled_tracks_figure(
    samples: SampleTensors, recording: str, out: Path, count: int = 8
) -> Path:
    """For ``count`` vehicles of ``recording``, each window's target position at its
    current time coloured by its lateral label: on the map (left) and as the offset across
    the road's main direction against time (right), where lane changes show as steps."""
    from citf_core.reporting.figures import _pyplot

    vehicles = pick_tracks(samples, recording, count)  # refuses an unknown recording
    plt = _pyplot()
    fig, (ax, side) = plt.subplots(1, 2, figsize=(12, 6))
    origin = samples.tensors["origin_xy_m"].numpy().astype(np.float64)
    ids = samples.tensors["vehicle_id"].numpy()
    t_s = samples.tensors["t_s"].numpy()
    lateral = samples.tensors["lateral"].numpy()
    in_rec = samples.recording == recording
    axes = _road_axes(origin[in_rec])
    for v in vehicles:
        rows = np.flatnonzero(in_rec & (ids == v))
        rows = rows[np.argsort(t_s[rows])]
        xy = origin[rows]
        across = xy @ axes[1]
        ax.plot(xy[:, 0], xy[:, 1], color="0.85", linewidth=3, zorder=1)
        side.plot(t_s[rows], across, color="0.85", linewidth=3, zorder=1)
        for k, name in enumerate(LATERAL_MANEUVERS):
            sel = lateral[rows] == k
            ax.scatter(xy[sel, 0], xy[sel, 1], s=9, color=LABEL_COLOURS[name], zorder=2)
            side.scatter(t_s[rows][sel], across[sel], s=9, color=LABEL_COLOURS[name], zorder=2)
        if len(xy) > 1:
            ax.annotate("", xy=xy[-1], xytext=xy[-2], arrowprops={"arrowstyle": "->"})
        ax.text(xy[0, 0], xy[0, 1], str(v), fontsize=7)
        side.text(t_s[rows][0], across[0], str(v), fontsize=7)
    for name, colour in LABEL_COLOURS.items():
        ax.scatter([], [], color=colour, label=name)
    ax.set_aspect("equal")
    ax.set_title(f"{recording}: lateral label of each window (0.2 s apart)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8)
    side.set_title("offset across the road's main direction")
    side.set_xlabel("time of the window (s)")
    side.set_ylabel("offset (m, left +)")
    side.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
