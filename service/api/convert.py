"""The compact JSON request (``PredictRequest``) as the plain SnapshotRequest the
predictor reads."""

from __future__ import annotations

from service.api.schemas import HistoryPoint, PredictRequest
from service.session import Snapshot, SnapshotRequest, VehicleId
from service.session.replay import Timed


class SentHistory:
    """A vehicle's sent history points, made observations only when replayed: that runs in
    the predictor's step thread, whereas a stateless request's many points converted here
    would hold up the event loop."""

    __slots__ = ("_points", "_vehicle_id")

    def __init__(self, vehicle_id: VehicleId, points: list[HistoryPoint]) -> None:
        self._vehicle_id = vehicle_id
        self._points = points

    def times_s(self) -> list[float]:
        return [p.t for p in self._points]

    def points(self) -> list[Timed]:
        return [(p.t, p.observation(self._vehicle_id)) for p in self._points]


def snapshot_request(body: PredictRequest) -> SnapshotRequest:
    """The request's snapshot, the vehicles' histories and the answer's options."""
    vehicles = body.vehicles
    return SnapshotRequest(
        snapshot=Snapshot(body.timestamp, tuple(v.current() for v in vehicles)),
        histories=tuple(SentHistory(v.id, v.history or []) for v in vehicles),
        targets=tuple(body.targets) if body.targets is not None else None,
        max_paths=body.max_paths,
        kinematic_fallback=body.kinematic_fallback,
        frame_id=body.frame_id,
    )
