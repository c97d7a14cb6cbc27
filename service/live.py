"""The live feed: each answer of a watched session, handed to its watchers (the live view).

No web imports. :meth:`Predictor.predict` publishes every answer of a kept session; the
feed does nothing for a session nobody watches (one dict look-up), so that serving pays
only for views that are open. A watcher holds the latest message only: one that reads
slower than the session advances skips to the newest answer instead of falling behind.
Watching reads nothing from the session and changes nothing in it.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import orjson

from service.path_json import render_paths
from service.session import Observation, SnapshotRequest

log = logging.getLogger("citf.service")
SessionKey = tuple[str, str]  # (owner, session id), as the session store keys sessions
MIN_SPEED_MPS = 0.5  # slower than this, a velocity's direction is no heading


class Watch:
    """One watcher's mailbox: the latest message (JSON bytes) not yet taken."""

    def __init__(self) -> None:
        self._latest: bytes | None = None
        self._ready = asyncio.Event()

    def put(self, message: bytes) -> None:
        self._latest = message
        self._ready.set()

    async def take(self, timeout_s: float) -> bytes | None:
        """The latest message once there is one; None after ``timeout_s`` without one."""
        try:
            await asyncio.wait_for(self._ready.wait(), timeout_s)
        except TimeoutError:
            return None
        self._ready.clear()
        message, self._latest = self._latest, None
        return message


class LiveFeed:
    """Watchers by (owner, session id); every method runs on the event loop."""

    def __init__(self) -> None:
        self._watches: dict[SessionKey, set[Watch]] = {}

    def watchers(self, owner: str, session_id: str) -> int:
        return len(self._watches.get((owner, session_id), ()))

    @contextlib.contextmanager
    def watch(self, owner: str, session_id: str) -> Iterator[Watch]:
        """A Watch of the owner's session for the duration of the ``with`` block."""
        key, watch = (owner, session_id), Watch()
        self._watches.setdefault(key, set()).add(watch)
        try:
            yield watch
        finally:
            watches = self._watches[key]
            watches.discard(watch)
            if not watches:
                del self._watches[key]

    def publish(
        self, owner: str, session_id: str, request: SnapshotRequest, answer: dict[str, Any]
    ) -> None:
        """Hand the answer to the session's watchers, if it has any."""
        watches = self._watches.get((owner, session_id))
        if not watches:
            return
        try:
            message = live_message(request, answer)
        except Exception:  # a view must never fail the answer of the client driving it
            log.exception("citf: live view message of session %r", session_id)
            return
        for watch in watches:
            watch.put(message)


def live_message(request: SnapshotRequest, answer: dict[str, Any]) -> bytes:
    """``{"stamp", "frame_id", "vehicles": [...], "answer": {...}}`` as JSON: the snapshot's
    vehicles as drawn (id, x, y in m, heading in rad or null, length and width in m or
    null) and the answer in the compact form (an Autoware answer's path tables rendered)."""
    objects = [_compact(o) for o in answer["objects"]]
    return orjson.dumps(
        {
            "stamp": request.snapshot.timestamp_s,
            "frame_id": request.frame_id,
            "vehicles": [_vehicle(v) for v in request.snapshot.vehicles],
            "answer": {**answer, "objects": objects},
        }
    )


def heading_rad(vehicle: Observation) -> float | None:
    """The sent heading, else the direction of a sent velocity of at least MIN_SPEED_MPS,
    else None (unknown: drawn as a dot)."""
    if vehicle.heading_rad is not None:
        return vehicle.heading_rad
    vx, vy = vehicle.vx_mps, vehicle.vy_mps
    if vx is None or vy is None or math.hypot(vx, vy) < MIN_SPEED_MPS:
        return None
    return math.atan2(vy, vx)


def _vehicle(v: Observation) -> dict[str, Any]:
    return {
        "id": v.vehicle_id, "x": v.x_m, "y": v.y_m, "heading": heading_rad(v),
        "length": v.length_m, "width": v.width_m,
    }  # fmt: skip


def _compact(obj: dict[str, Any]) -> dict[str, Any]:
    """An answer object whose paths are (F, 6) tables (the Autoware renderer's) with
    them rendered as the compact answer's point lists; others are returned as they are."""
    paths = obj["predicted_paths"]
    if not any(isinstance(p["path"], np.ndarray) for p in paths):
        return obj
    rendered = render_paths(np.stack([p["path"] for p in paths]))
    compact = [{**p, "path": r} for p, r in zip(paths, rendered, strict=True)]
    return {**obj, "predicted_paths": compact}
