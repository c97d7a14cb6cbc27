"""What a session remembers to survive a lost replica: recent history and the resume rule.

A session is *suspect* after a 502/504 or a transport failure, or when a vehicle that the
model predicted is suddenly pending, or predicted kinematically, again (a load balancer
moved the session to a replica that created it empty). A suspect session asks
``GET /v1/sessions/{id}`` before its next snapshot: 404 (lost) — or fewer snapshots than
it has sent (recreated; deleted first) — means the next snapshot carries every vehicle's
``history``, the stateless form that rebuilds the session (docs/service.md).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

# Enough for the model's 3 s window on the 0.2 s grid plus one step of slack.
HISTORY_S = 3.4
# Statuses that may mean the session's replica is gone (nginx answers them for a dead one).
SUSPECT_STATUSES = frozenset({502, 504})
_MOTION = ("x", "y", "vx", "vy", "heading")


@dataclass
class ResumeState:
    """Per-session bookkeeping of the resume protocol."""

    suspect: bool = False
    resume_next: bool = False
    applied: int = 0  # snapshots the server should have since the session was (re)built
    ready: set[int | str] = field(default_factory=set)
    history: dict[int | str, deque[dict[str, float]]] = field(default_factory=dict)
    lost: int = 0  # 404 on the probe
    recreated: int = 0  # probe found an emptier session than ours
    resumes: int = 0  # snapshots sent with history that succeeded

    def body(self, session_id: str, t_s: float, vehicles: list[dict[str, Any]]) -> dict[str, Any]:
        """The request for this snapshot; with histories when resuming. Then remembers it."""
        self._forget_before(t_s - HISTORY_S)
        out = vehicles
        if self.resume_next:
            out = [{**v, "history": list(self.history.get(v["id"], ()))} for v in vehicles]
        for v in vehicles:
            point = {"t": t_s, **{k: v[k] for k in _MOTION if k in v}}
            self.history.setdefault(v["id"], deque()).append(point)
        return {"session_id": session_id, "timestamp": t_s, "vehicles": out}

    def on_answer(self, status: int | None, body: dict[str, Any] | None, sent_ids: set) -> None:
        """Update after the service answered (or did not) one snapshot."""
        if status is None or status in SUSPECT_STATUSES:
            self.suspect = True
            return
        if status != 200 or body is None:
            return  # 4xx / 503 shed: the session is intact, the snapshot was refused
        objects = body.get("objects", [])
        by_model = {o["object_id"] for o in objects if o.get("source", "model") == "model"}
        unready = set(body.get("pending", [])) | {o["object_id"] for o in objects} - by_model
        if not self.resume_next and self.ready & unready & sent_ids:
            self.suspect = True  # the model's before, pending or kinematic now: state lost
        if self.resume_next:
            self.resumes += 1
            self.resume_next, self.applied = False, 0
        self.applied += 1
        self.ready = by_model

    def on_probe(self, status: int | None, info: dict[str, Any] | None) -> bool:
        """Decide after ``GET /v1/sessions/{id}``; True when the session must be deleted."""
        if status == 404:
            self.lost += 1
            self.suspect, self.resume_next = False, True
            return False
        if status == 200 and info is not None:
            self.suspect = False
            if int(info.get("snapshots", 0)) < self.applied:
                self.recreated += 1
                self.resume_next = True
                return True
            return False
        self.resume_next = True  # cannot tell: history is ignored by a session that exists
        return False

    def _forget_before(self, t_min_s: float) -> None:
        for vid in list(self.history):
            points = self.history[vid]
            while points and points[0]["t"] < t_min_s:
                points.popleft()
            if not points:
                del self.history[vid]
