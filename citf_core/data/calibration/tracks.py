"""Track helpers shared by the calibration measures (tables sorted by track and time)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from citf_core.data.table import recording_time_steps, sort_track_table


def track_starts(df: pd.DataFrame) -> np.ndarray:
    """Row index where each track of sorted ``df`` starts, shape ``(tracks + 1,)`` with the
    row count appended."""
    rec = pd.factorize(df["recording"])[0]
    vid = df["vehicle_id"].to_numpy()
    change = (rec[1:] != rec[:-1]) | (vid[1:] != vid[:-1])
    return np.concatenate([[0], np.flatnonzero(change) + 1, [len(df)]]).astype(np.int64)


def time_step_s(df: pd.DataFrame) -> float:
    """The one time step (s) of the table; a ``ValueError`` when recordings differ."""
    steps = {round(v, 6) for v in recording_time_steps(df).values()}
    if len(steps) != 1:
        raise ValueError(f"calibration needs one time step, got {sorted(steps)}")
    return steps.pop()


def cut_into_pieces(df: pd.DataFrame, piece_s: float) -> pd.DataFrame:
    """Tracks cut into consecutive pieces of at most ``piece_s`` s, each its own vehicle.

    Real recordings see a vehicle for a few seconds only; cutting simulated tracks the
    same way makes per-track measures (oscillations, censored lane changes) comparable.
    """
    df = sort_track_table(df)
    dt = time_step_s(df)
    starts = track_starts(df)
    lengths = np.diff(starts)
    first = np.repeat(starts[:-1], lengths)
    k = (np.arange(len(df)) - first) // max(1, round(piece_s / dt))
    track = np.repeat(np.arange(len(lengths)), lengths)
    out = df.copy()
    # a fresh id per (track, piece); order by track then piece keeps the sort
    out["vehicle_id"] = pd.factorize(track.astype(np.int64) * 1_000_000 + k)[0]
    return out


def moving_average(values: np.ndarray, starts: np.ndarray, half_width: int) -> np.ndarray:
    """Centred moving average over ``2 * half_width + 1`` samples within each track.

    ``values`` shape ``(N,)``; ``starts`` from :func:`track_starts`. The window shrinks at
    track ends instead of reaching into the neighbouring track.
    """
    lengths = np.diff(starts)
    first = np.repeat(starts[:-1], lengths)
    stop = np.repeat(starts[1:], lengths)
    i = np.arange(len(values))
    lo, hi = np.maximum(i - half_width, first), np.minimum(i + half_width + 1, stop)
    cumsum = np.concatenate([[0.0], np.cumsum(values)])
    return (cumsum[hi] - cumsum[lo]) / (hi - lo)


def longitudinal(df: pd.DataFrame, x: str, y: str) -> np.ndarray:
    """Component of the vector columns ``(x, y)`` along the heading, shape ``(N,)``."""
    h = df["heading"].to_numpy()
    return df[x].to_numpy() * np.cos(h) + df[y].to_numpy() * np.sin(h)
