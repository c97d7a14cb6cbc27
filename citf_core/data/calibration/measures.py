"""All calibration measures of one or several canonical tables, and their summary.

``measure_table`` reduces a table to samples (speeds, accelerations, headways, lane-change
durations, swings) and counts; ``merge`` adds those of several tables (so many simulated
chunks never sit in memory together); ``summarise`` gives the percentiles and rates that
``docs/data.md`` compares. Distributions of per-row quantities use rows every
``every_s`` s, so 10 Hz and 25 Hz tables weigh time alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from citf_core.data.calibration.headway import time_headways_s
from citf_core.data.calibration.lane_changes import measure_lane_changes
from citf_core.data.calibration.oscillation import measure_swings
from citf_core.data.calibration.tracks import cut_into_pieces, longitudinal, time_step_s
from citf_core.data.stats import STOPPED_MPS
from citf_core.data.table import sort_track_table

PERCENTILES = (5, 25, 50, 75, 95)
SAMPLE_NAMES = (
    "speed_mps",
    "accel_mps2",
    "headway_s",
    "lc_duration_s",
    "swing_amplitude_mps",
    "swing_period_s",
)


@dataclass
class Measurements:
    """Samples (``samples[name]``, shape ``(n,)`` each, units in the name) and totals.

    ``vehicle_km`` and ``vehicle_h`` are the distance and time driven over all rows;
    ``lane_changes`` counts lane-id steps with a lateral movement, ``renumberings`` those
    without, ``censored`` the lane changes without a duration.
    """

    samples: dict[str, np.ndarray] = field(default_factory=dict)
    rows: int = 0
    tracks: int = 0
    vehicle_km: float = 0.0
    vehicle_h: float = 0.0
    stopped_rows: int = 0
    lane_changes: int = 0
    renumberings: int = 0
    censored: int = 0


def measure_table(
    df: pd.DataFrame, every_s: float = 0.5, piece_s: float | None = None
) -> Measurements:
    """Measurements of canonical table ``df`` (one time step), tracks cut to ``piece_s``."""
    df = sort_track_table(df) if piece_s is None else cut_into_pieces(df, piece_s)
    if len(df) == 0:
        return Measurements({n: np.zeros(0) for n in SAMPLE_NAMES})
    dt = time_step_s(df)
    speed = np.hypot(df["vx"].to_numpy(), df["vy"].to_numpy())
    stride = max(1, round(every_s / dt))
    on_grid = np.round(df["t"].to_numpy() / dt).astype(np.int64) % stride == 0
    grid = df.loc[on_grid]
    lcs = measure_lane_changes(df, dt)
    swings = measure_swings(df, dt)
    samples = {
        "speed_mps": speed[on_grid],
        "accel_mps2": longitudinal(grid, "ax", "ay"),
        "headway_s": time_headways_s(grid),
        "lc_duration_s": lcs.durations_s,
        "swing_amplitude_mps": swings.amplitudes_mps,
        "swing_period_s": swings.periods_s,
    }
    return Measurements(
        samples=samples,
        rows=len(df),
        tracks=int(df[["recording", "vehicle_id"]].drop_duplicates().shape[0]),
        vehicle_km=float(speed.sum() * dt / 1000.0),
        vehicle_h=len(df) * dt / 3600.0,
        stopped_rows=int((speed < STOPPED_MPS).sum()),
        lane_changes=lcs.lane_changes,
        renumberings=lcs.renumberings,
        censored=lcs.censored,
    )


def merge(parts: list[Measurements]) -> Measurements:
    """The measurements of several tables together (samples concatenated, totals added)."""
    out = Measurements(
        {
            n: np.concatenate([p.samples[n] for p in parts]) if parts else np.zeros(0)
            for n in SAMPLE_NAMES
        }
    )
    for name in (
        "rows",
        "tracks",
        "vehicle_km",
        "vehicle_h",
        "stopped_rows",
        "lane_changes",
        "renumberings",
        "censored",
    ):
        setattr(out, name, sum(getattr(p, name) for p in parts))
    return out


def _percentiles(values: np.ndarray) -> dict[str, float | int]:
    if len(values) == 0:
        return {"n": 0}
    pct = np.percentile(values, PERCENTILES)
    return {"n": len(values), "mean": float(values.mean())} | {
        f"p{q}": float(v) for q, v in zip(PERCENTILES, pct, strict=True)
    }


def summarise(m: Measurements) -> dict[str, object]:
    """Percentiles of every sample and the rates: lane changes per vehicle-km and -hour,
    swings per vehicle-minute, share of rows below ``STOPPED_MPS``."""
    s = m.samples
    headway = s["headway_s"]
    return {
        "rows": m.rows,
        "tracks": m.tracks,
        "vehicle_km": m.vehicle_km,
        "vehicle_h": m.vehicle_h,
        "stopped_share": m.stopped_rows / m.rows if m.rows else 0.0,
        "distributions": {n: _percentiles(s[n]) for n in SAMPLE_NAMES},
        "headway_below_1s_share": float(np.mean(headway < 1.0)) if len(headway) else 0.0,
        "accel_below_minus_2_share": float(np.mean(s["accel_mps2"] < -2.0))
        if len(s["accel_mps2"])
        else 0.0,
        "lane_changes": m.lane_changes,
        "renumberings": m.renumberings,
        "censored": m.censored,
        "lane_changes_per_vehicle_km": m.lane_changes / m.vehicle_km if m.vehicle_km else 0.0,
        "lane_changes_per_vehicle_h": m.lane_changes / m.vehicle_h if m.vehicle_h else 0.0,
        "swings_per_vehicle_min": len(s["swing_amplitude_mps"]) / (m.vehicle_h * 60)
        if m.vehicle_h
        else 0.0,
    }
