"""Per-stream state of the service: plain classes, no web imports (unit-tested alone)."""

from service.session.errors import (
    InputError,
    SessionLimitError,
    StaleTimestampError,
    TooLargeError,
    UnknownSessionError,
)
from service.session.inputs import TargetInputs, target_inputs
from service.session.observation import Observation, Snapshot, VehicleId
from service.session.request import SnapshotRequest
from service.session.session import Session, SessionConfig

__all__ = [
    "InputError",
    "Observation",
    "Session",
    "SessionConfig",
    "SessionLimitError",
    "Snapshot",
    "SnapshotRequest",
    "StaleTimestampError",
    "TargetInputs",
    "TooLargeError",
    "UnknownSessionError",
    "VehicleId",
    "target_inputs",
]
