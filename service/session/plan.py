"""What one observation does to its vehicle's track, computed without mutating anything.

A snapshot is first turned into one :class:`TrackPlan` per vehicle (pure: a continuing
track is planned on a copy), then the session steps the features and commits the plans; a
rejected snapshot therefore leaves the session exactly as it was, and a committed one
replaces the session's objects without changing them (:meth:`Session.restore`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from citf_core.sampling.grid import resample
from service.session.jump import jumped
from service.session.observation import Observation, VehicleId
from service.session.track import VehicleTrack


@dataclass(frozen=True, kw_only=True)  # four floats and three arrays: by name
class TrackPlan:
    """The new grid steps of one vehicle after an observation at ``t_s``.

    ticks: (G,) int64 grid indices emitted (increasing); values: (G, 7). ``restart`` means
    a fresh track replaces the old one (first sighting, back after more than the maximum
    gap, or a position its motion cannot reach: :mod:`service.session.jump`).
    ``values_now``: (7,) the raw observation with derived parts filled.
    """

    vehicle_id: VehicleId
    t_s: float
    track: VehicleTrack
    restart: bool
    ticks: np.ndarray
    values: np.ndarray
    values_now: np.ndarray
    heading_raw: float
    heading_correction: float
    velocity_known: bool


def plan_observation(
    obs: Observation,
    t_s: float,
    track: VehicleTrack | None,
    *,
    scene_tick: int | None,
    history_steps: int,
    dt_s: float,
    max_gap_s: float,
) -> TrackPlan:
    """The plan of one observation; ``scene_tick`` is the session's last stepped grid index."""
    restart = (
        track is None
        or track.last_t_s is None
        or t_s - track.last_t_s > max_gap_s
        or jumped(obs, t_s, track)
    )
    base = VehicleTrack(history_steps) if restart or track is None else track.copy()
    heading_raw = math.nan if obs.heading_rad is None else float(obs.heading_rad)
    unwrapped, correction = base.unwrap_heading(heading_raw)
    now = _values_now(obs, t_s, base, unwrapped)
    velocity_known = obs.vx_mps is not None or base.last_t_s is not None
    if not velocity_known:
        ticks, values = np.zeros(0, np.int64), np.zeros((0, now.size))
    elif base.last_t_s is None:
        ticks, values = resample(np.array([t_s]), now[None], dt_s, scene_tick)
    else:
        prev = base.last_values.copy()
        if not base.velocity_known:
            prev[2:6] = now[2:6]  # first sighting without velocity: backfill with the first
        k_after = base.last_tick if base.last_tick is not None else scene_tick
        ticks, values = resample(
            np.array([base.last_t_s, t_s]), np.array((prev, now)), dt_s, k_after
        )
    return TrackPlan(
        vehicle_id=obs.vehicle_id,
        t_s=t_s,
        track=base,
        restart=restart,
        ticks=ticks,
        values=values,
        values_now=now,
        heading_raw=heading_raw,
        heading_correction=correction,
        velocity_known=velocity_known,
    )


def _values_now(obs: Observation, t_s: float, base: VehicleTrack, heading: float) -> np.ndarray:
    """(7,) x, y, vx, vy, ax, ay, unwrapped heading; velocity and acceleration derived as
    backward differences from the last observation when not sent (0 when underivable)."""
    with np.errstate(over="ignore", invalid="ignore"):  # inf or NaN: validate_derived refuses
        return _derived(obs, t_s, base, heading)


def _derived(obs: Observation, t_s: float, base: VehicleTrack, heading: float) -> np.ndarray:
    out = np.empty(7)  # written in place: this runs once per vehicle and snapshot
    out[0], out[1] = obs.x_m, obs.y_m
    prev_t = base.last_t_s
    if obs.vx_mps is not None and obs.vy_mps is not None:
        out[2], out[3] = obs.vx_mps, obs.vy_mps
    elif prev_t is not None:
        out[2:4] = (out[0:2] - base.last_values[0:2]) / (t_s - prev_t)
    else:
        out[2:4] = 0.0
    if obs.ax_mps2 is not None and obs.ay_mps2 is not None:
        out[4], out[5] = obs.ax_mps2, obs.ay_mps2
    elif prev_t is not None and base.velocity_known:
        out[4:6] = (out[2:4] - base.last_values[2:4]) / (t_s - prev_t)
    else:
        out[4:6] = 0.0
    out[6] = heading
    return out
