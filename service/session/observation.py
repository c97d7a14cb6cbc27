"""What a client sends about one vehicle at one time, as plain typed values."""

from __future__ import annotations

from dataclasses import dataclass

VehicleId = int | str


@dataclass(frozen=True)
class Observation:
    """One vehicle at one time, world frame, SI units; None = not sent (derived or NaN)."""

    vehicle_id: VehicleId
    x_m: float
    y_m: float
    vx_mps: float | None = None
    vy_mps: float | None = None
    ax_mps2: float | None = None
    ay_mps2: float | None = None
    heading_rad: float | None = None
    length_m: float | None = None
    width_m: float | None = None


@dataclass(frozen=True)
class Snapshot:
    """The scene at ``timestamp_s``: every vehicle the client perceives then."""

    timestamp_s: float
    vehicles: tuple[Observation, ...]


def id_order_key(vehicle_id: VehicleId) -> tuple[bool, int | str]:
    """Sort key of ids: ints ascending (as the offline pipeline orders rows), then strings."""
    return (isinstance(vehicle_id, str), vehicle_id)
