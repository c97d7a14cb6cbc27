"""Summary facts of a canonical table: what docs and conversion logs report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from citf_core.data.table import recording_time_steps, sort_track_table

STOPPED_MPS = 2.0  # below ~7 km/h a vehicle counts as stopped in stop-and-go


@dataclass(frozen=True)
class TableStats:
    """Counts, time steps, speed distribution (m/s) and lateral smoothness (m per step)."""

    rows: int
    vehicles: int
    recordings: int
    time_steps_s: tuple[float, ...]
    duration_s: float
    speed_percentiles_mps: dict[str, float]
    stopped_fraction: float
    lane_changes: int
    max_lateral_step_m: float
    p999_lateral_step_m: float

    def lines(self) -> list[str]:
        """Human-readable lines, one fact each."""
        pct = ", ".join(f"{k} {v:.1f}" for k, v in self.speed_percentiles_mps.items())
        steps = ", ".join(f"{s:g}" for s in self.time_steps_s)
        return [
            f"rows {self.rows}, vehicles {self.vehicles}, recordings {self.recordings}",
            f"time step(s) {steps} s, span {self.duration_s:.1f} s",
            f"speed percentiles (m/s): {pct}",
            f"share of rows below {STOPPED_MPS} m/s: {self.stopped_fraction:.3f}",
            f"lane changes (lane_id steps): {self.lane_changes}",
            f"lateral step per sample: max {self.max_lateral_step_m:.3f} m, "
            f"99.9% {self.p999_lateral_step_m:.3f} m",
        ]


def table_stats(df: pd.DataFrame) -> TableStats:
    """Facts of canonical table ``df``; lateral steps are perpendicular to the heading."""
    df = sort_track_table(df)
    speed = np.hypot(df["vx"].to_numpy(), df["vy"].to_numpy())
    rec, vid = df["recording"].to_numpy(), df["vehicle_id"].to_numpy()
    same = (rec[1:] == rec[:-1]) & (vid[1:] == vid[:-1])
    dx, dy = np.diff(df["x"].to_numpy()), np.diff(df["y"].to_numpy())
    h = df["heading"].to_numpy()[:-1]
    lateral = np.abs(-np.sin(h) * dx + np.cos(h) * dy)[same]
    lane = df["lane_id"].astype("float64").to_numpy()
    lane_step = same & ~np.isnan(lane[1:]) & ~np.isnan(lane[:-1]) & (lane[1:] != lane[:-1])
    quantiles = {f"p{q}": float(np.percentile(speed, q)) for q in (1, 5, 25, 50, 75, 95, 99)}
    return TableStats(
        rows=len(df),
        vehicles=int(df[["recording", "vehicle_id"]].drop_duplicates().shape[0]),
        recordings=int(df["recording"].nunique()),
        time_steps_s=tuple(sorted({round(v, 6) for v in recording_time_steps(df).values()})),
        duration_s=float(df["t"].max() - df["t"].min()) if len(df) else 0.0,
        speed_percentiles_mps=quantiles,
        stopped_fraction=float(np.mean(speed < STOPPED_MPS)),
        lane_changes=int(lane_step.sum()),
        max_lateral_step_m=float(lateral.max()) if len(lateral) else 0.0,
        p999_lateral_step_m=float(np.percentile(lateral, 99.9)) if len(lateral) else 0.0,
    )
