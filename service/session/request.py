"""One snapshot to answer, in plain types: what the predictor reads of a request.

The API layer converts its JSON forms (the compact request, the Autoware one, a stream
message) into a :class:`SnapshotRequest`; nothing here knows about them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from service.session.observation import Snapshot, VehicleId
from service.session.replay import Timed


class History(Protocol):
    """One vehicle's past, oldest first. A kept session reads only the times (it checks
    them and replays nothing), so an implementation may build the observations on demand."""

    def times_s(self) -> list[float]:
        """The points' times, s."""

    def points(self) -> list[Timed]:
        """(t in s, the vehicle then) of each point."""


@dataclass(frozen=True)
class TimedHistory:
    """A History held as its (t, observation) pairs."""

    pairs: tuple[Timed, ...] = ()

    def times_s(self) -> list[float]:
        return [t for t, _ in self.pairs]

    def points(self) -> list[Timed]:
        return list(self.pairs)


@dataclass(frozen=True)
class SnapshotRequest:
    """A snapshot and how to answer it.

    histories: one per vehicle of the snapshot, in its order, or none at all (no vehicle
    sent a history); targets: the ids to predict (None: every vehicle); max_paths: the
    most probable paths per object to return (None: every mode); kinematic_fallback:
    whether targets without the model's history get a kinematic path; frame_id: echoed in
    the answer's header.
    """

    snapshot: Snapshot
    histories: tuple[History, ...] = ()
    targets: tuple[VehicleId, ...] | None = None
    max_paths: int | None = None
    kinematic_fallback: bool = True
    frame_id: str = "map"

    def __post_init__(self) -> None:
        vehicles = len(self.snapshot.vehicles)
        if self.histories and len(self.histories) != vehicles:
            raise ValueError(f"{len(self.histories)} histories for {vehicles} vehicles")

    def history_times(self) -> list[list[float]]:
        """Each vehicle's history times, s, in the snapshot's vehicle order."""
        if not self.histories:
            return [[] for _ in self.snapshot.vehicles]
        return [h.times_s() for h in self.histories]

    def history_points(self) -> list[list[Timed]]:
        """Each vehicle's history as (t, observation), in the snapshot's vehicle order."""
        if not self.histories:
            return [[] for _ in self.snapshot.vehicles]
        return [h.points() for h in self.histories]
