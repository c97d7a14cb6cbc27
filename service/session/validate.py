"""Checks of a snapshot that need no session state; each error names the field."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from service.session.errors import InputError, TooLargeError
from service.session.observation import Observation, Snapshot, VehicleId

# Bounds of sent speeds and accelerations (the API schema's) and of the ones a session
# derives from consecutive positions or velocities when they are not sent.
MAX_SPEED_MPS = 1e3
MAX_ACCEL_MPS2 = 1e3
_PAIRS = (("vx_mps", "vy_mps", "vx", "vy"), ("ax_mps2", "ay_mps2", "ax", "ay"))
_NUMBERS = {
    "x_m": "x",
    "y_m": "y",
    "vx_mps": "vx",
    "vy_mps": "vy",
    "ax_mps2": "ax",
    "ay_mps2": "ay",
    "heading_rad": "heading",
    "length_m": "length",
    "width_m": "width",
}


def validate_snapshot(snapshot: Snapshot, max_vehicles: int, prefix: str = "") -> None:
    """Raise InputError (naming e.g. ``vehicles[3].id``) unless the snapshot is usable.

    Checks: finite timestamp and numbers, at most ``max_vehicles`` vehicles (413), unique
    ids, velocity and acceleration components given in pairs, no two vehicles at the same
    position (the features are undefined there).
    """
    if not math.isfinite(snapshot.timestamp_s):
        raise InputError(f"{prefix}timestamp", "must be a finite number")
    if len(snapshot.vehicles) > max_vehicles:
        raise TooLargeError(
            f"{prefix}vehicles", f"{len(snapshot.vehicles)} vehicles, at most {max_vehicles}"
        )
    ids: dict[VehicleId, int] = {}
    places: dict[tuple[float, float], int] = {}
    for j, obs in enumerate(snapshot.vehicles):
        where = f"{prefix}vehicles[{j}]"
        _check_numbers(obs, where)
        if obs.vehicle_id in ids:
            raise InputError(
                f"{where}.id",
                f"duplicate id {obs.vehicle_id!r} (also vehicles[{ids[obs.vehicle_id]}])",
            )
        ids[obs.vehicle_id] = j
        place = (obs.x_m, obs.y_m)
        if place in places:
            other = snapshot.vehicles[places[place]].vehicle_id
            raise InputError(
                f"{where}.x",
                f"vehicle {obs.vehicle_id!r} is at the same position as vehicle {other!r} "
                f"(vehicles[{places[place]}]); coincident vehicles have no defined features",
            )
        places[place] = j


def _check_numbers(obs: Observation, where: str) -> None:
    for attr, name in _NUMBERS.items():
        value = getattr(obs, attr)
        if value is not None and not math.isfinite(value):
            raise InputError(f"{where}.{name}", f"must be a finite number, got {value!r}")
    for a, b, name_a, name_b in _PAIRS:
        if (getattr(obs, a) is None) != (getattr(obs, b) is None):
            raise InputError(
                f"{where}.{name_b if getattr(obs, b) is None else name_a}",
                f"{name_a} and {name_b} must be given together",
            )


def validate_derived(snapshot: Snapshot, values_now: Sequence[np.ndarray]) -> None:
    """Raise InputError unless the velocity and acceleration a session derives for each
    vehicle (``values_now[j]``: x, y, vx, vy, ax, ay, heading) are finite and within the
    bounds of sent ones: two positions microseconds apart, say, imply a speed no vehicle
    has, and the model would be fed it. The field is the sent number it comes from."""
    for j, (obs, now) in enumerate(zip(snapshot.vehicles, values_now, strict=True)):
        where = f"vehicles[{j}]"
        if obs.vx_mps is None and not _within(now[2:4], MAX_SPEED_MPS):
            raise InputError(
                f"{where}.x",
                f"vehicle {obs.vehicle_id!r}: the velocity derived from its last position, "
                f"({now[2]:.6g}, {now[3]:.6g}) m/s, is beyond {MAX_SPEED_MPS:g} m/s "
                "(send vx and vy, or positions further apart in time)",
            )
        if obs.ax_mps2 is None and not _within(now[4:6], MAX_ACCEL_MPS2):
            source = "x" if obs.vx_mps is None else "vx"
            raise InputError(
                f"{where}.{source}",
                f"vehicle {obs.vehicle_id!r}: the acceleration derived from its last velocity, "
                f"({now[4]:.6g}, {now[5]:.6g}) m/s^2, is beyond {MAX_ACCEL_MPS2:g} m/s^2 "
                "(send ax and ay, or observations further apart in time)",
            )


def _within(pair: np.ndarray, bound: float) -> bool:
    return bool((np.abs(pair) <= bound).all())  # False for NaN and inf too


def validate_targets(targets: Sequence[VehicleId], snapshot: Snapshot) -> list[VehicleId]:
    """Requested target ids, deduplicated in order; each must be a vehicle of the snapshot."""
    known = {obs.vehicle_id for obs in snapshot.vehicles}
    for i, vid in enumerate(targets):
        if vid not in known:
            raise InputError(f"targets[{i}]", f"id {vid!r} is not among this snapshot's vehicles")
    return list(dict.fromkeys(targets))
