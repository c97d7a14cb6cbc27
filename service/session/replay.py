"""Stateless mode: a snapshot whose vehicles carry their recent history -> snapshots to
replay into a fresh session.

The replay times are the union of every vehicle's history times; at a time a vehicle has
no sample of its own but lies inside its history span, it is placed by linear
interpolation between its two neighbouring samples. Those points lie on the vehicle's own
piecewise-linear path, so the grid values that follow are those of its own samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields, replace
from typing import Any

import numpy as np

from service.session.errors import InputError, TooLargeError
from service.session.observation import Observation, Snapshot

Timed = tuple[float, Observation]
_OPTIONAL = tuple(f.name for f in fields(Observation) if f.name not in ("vehicle_id",))


def history_snapshots(
    snapshot: Snapshot, histories: Sequence[Sequence[Timed]], max_points: int
) -> list[Snapshot]:
    """Snapshots before ``snapshot`` rebuilt from ``histories[j]`` of ``vehicles[j]``.

    Each history must be strictly time-ordered and before the snapshot's timestamp, and
    all of them together hold at most ``max_points`` distinct times (TooLargeError, 413).
    """
    times = check_histories(
        snapshot.timestamp_s, [[t for t, _ in h] for h in histories], max_points
    )
    tracks = [
        [*hist, (snapshot.timestamp_s, obs)]
        for obs, hist in zip(snapshot.vehicles, histories, strict=True)
    ]
    stamps = [np.array([t for t, _ in track]) for track in tracks]  # once, not per time
    out = []
    for t in times:
        found = (_at(track, ts, t) for track, ts in zip(tracks, stamps, strict=True))
        present = [o for o in found if o is not None]
        out.append(Snapshot(t, tuple(present)))
    return out


def check_histories(
    until_s: float, histories: Sequence[Sequence[float]], max_points: int
) -> list[float]:
    """The sorted distinct times of the vehicles' histories (their points' times, in the
    request's vehicle order) after the checks of :func:`history_snapshots` (InputError /
    TooLargeError naming the field). A kept session ignores the histories a request
    carries but is held to the same checks, so a request is refused alike whether or not
    the replica knows its session."""
    for j, hist in enumerate(histories):
        _check_history(hist, until_s, max_points, f"vehicles[{j}].history")
    times = sorted({t for hist in histories for t in hist})
    if len(times) > max_points:  # each is a snapshot to replay: 50 vehicles at 200 times
        # of their own took 19 s of the event loop
        raise TooLargeError(
            "vehicles.history",
            f"{len(times)} distinct times across the vehicles' histories, at most "
            f"{max_points}: send the histories at shared times (the sensor's frames)",
        )
    return times


def _check_history(hist: Sequence[float], until_s: float, max_points: int, where: str) -> None:
    if len(hist) > max_points:
        raise TooLargeError(where, f"{len(hist)} points, at most {max_points}")
    for i, t in enumerate(hist):
        if not math.isfinite(t):
            raise InputError(f"{where}[{i}].t", "must be a finite number")
        if i and t <= hist[i - 1]:
            raise InputError(f"{where}[{i}].t", f"{t!r} is not after the previous point's time")
        if t >= until_s:
            raise InputError(f"{where}[{i}].t", f"{t!r} is not before the snapshot's timestamp")


def _at(track: list[Timed], ts: np.ndarray, t: float) -> Observation | None:
    """The track's observation at t (ts: its times): its own, interpolated inside its
    span, else None."""
    i = int(np.searchsorted(ts, t))
    if i < len(ts) and ts[i] == t:
        return track[i][1]
    if i == 0 or i == len(ts):
        return None
    (t0, a), (t1, b) = track[i - 1], track[i]
    w = (t - t0) / (t1 - t0)
    changes: dict[str, Any] = {}
    for name in _OPTIONAL:
        va, vb = getattr(a, name), getattr(b, name)
        if va is None or vb is None:
            changes[name] = None if name not in ("x_m", "y_m") else va + w * (vb - va)
            continue
        if name == "heading_rad":
            va, vb = np.unwrap([va, vb]).tolist()
        changes[name] = va + w * (vb - va)
    return replace(a, **changes)
