"""Checks of a snapshot that need no session state; each error names the field."""

from __future__ import annotations

import math
from collections.abc import Sequence

from service.session.errors import InputError, TooLargeError
from service.session.observation import Observation, Snapshot, VehicleId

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


def validate_targets(targets: Sequence[VehicleId], snapshot: Snapshot) -> list[VehicleId]:
    """Requested target ids, deduplicated in order; each must be a vehicle of the snapshot."""
    known = {obs.vehicle_id for obs in snapshot.vehicles}
    for i, vid in enumerate(targets):
        if vid not in known:
            raise InputError(f"targets[{i}]", f"id {vid!r} is not among this snapshot's vehicles")
    return list(dict.fromkeys(targets))
