"""A request's step of its session: checks, plan, commit, the targets' model inputs (or
the last forward pass to reuse), and the way back when the pass is refused after all.

The predictor calls :meth:`SessionStepper.step` once per request, then
:meth:`SessionStepper.remember` with the forward pass or :meth:`SessionStepper.take_back`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from service.session.errors import InputError
from service.session.inputs import TargetInputs, target_inputs, tick_offset_s, wanted_targets
from service.session.observation import VehicleId
from service.session.replay import check_histories, history_snapshots
from service.session.request import SnapshotRequest
from service.session.session import (
    Reusable,
    ReuseKey,
    Session,
    SessionConfig,
    SessionState,
    SessionStep,
)
from service.session.store import SessionStore

if TYPE_CHECKING:
    from service.inference import InferenceResult


@dataclass(frozen=True)
class Tick:
    """One request's step: the session after it, the ids whose track restarted, the reuse
    key (None for a throwaway session), the last forward pass to reuse (None: run the
    model), the targets' inputs, and where the session lives with how it was before (None
    for a new one), for :meth:`SessionStepper.take_back`."""

    session: Session
    restarted: set[object]
    key: ReuseKey | None
    hit: Reusable | None
    inputs: TargetInputs
    session_id: str | None
    owner: str
    before: SessionState | None


class SessionStepper:
    """Advances the store's sessions (or a throwaway one) by one request each.

    ``max_history_points`` bounds the distinct history times a request may carry (413).
    """

    def __init__(self, store: SessionStore, config: SessionConfig, max_history_points: int) -> None:
        self.store = store
        self.config = config
        self.max_history_points = max_history_points

    def step(
        self,
        request: SnapshotRequest,
        session_id: str | None,
        owner: str,
        *,
        before_pass: Callable[[], None],
    ) -> Tick:
        """The session advanced by the request's snapshot and its targets' inputs (or the
        last forward pass to reuse), holding the store's lock while the session changes
        (the session routes read it). ``before_pass`` is called before anything changes
        when the answer needs a new forward pass, and refuses the step by raising."""
        snapshot = request.snapshot
        wanted = wanted_targets(snapshot, request.targets)  # before anything is mutated
        with self.store.lock:
            session, restarted, before = self._advance(
                request, session_id, owner, wanted, before_pass
            )
            key = session.reuse_key(wanted) if session_id is not None else None
            hit = session.reusable if key is not None else None
            if hit is not None and hit.key == key:
                inputs = replace(hit.inputs, offset_s=tick_offset_s(session, snapshot))
            else:
                hit, inputs = None, target_inputs(session, snapshot, wanted)
        return Tick(
            session=session, restarted=restarted, key=key, hit=hit, inputs=inputs,
            session_id=session_id, owner=owner, before=before,
        )  # fmt: skip

    def remember(self, tick: Tick, result: InferenceResult | None) -> None:
        """Keep the forward pass on the session under the tick's key, unless a later
        snapshot moved the session on during the pass."""
        key, session = tick.key, tick.session
        if key is not None and key == session.reuse_key(key[2]):
            session.reusable = Reusable(key, tick.inputs.frames_only(), result)

    def take_back(self, tick: Tick) -> None:
        """Undo a step whose forward pass was refused after all (422): a kept session goes
        back to how it was unless a later snapshot was committed on top of this one during
        the pass (then there is nothing clean to go back to); a new one leaves the store."""
        if tick.session_id is None:
            return
        if tick.before is None:
            if self.store.find(tick.session_id, tick.owner) is tick.session:
                self.store.delete(tick.session_id, tick.owner)
        elif tick.session.snapshots == tick.before.snapshots + 1:
            tick.session.restore(tick.before)

    def _advance(
        self,
        request: SnapshotRequest,
        session_id: str | None,
        owner: str,
        wanted: list[VehicleId],
        before_pass: Callable[[], None],
    ) -> tuple[Session, set[object], SessionState | None]:
        """The session after the snapshot, the ids whose track restarted, and the kept
        session as it was before (None for a new one). ``before_pass`` may refuse before
        anything changes, so that a retry can succeed; a kept session between two ticks,
        for the same targets, needs no new pass and does not ask."""
        snapshot = request.snapshot
        existing = self.store.find(session_id, owner) if session_id is not None else None
        if existing is not None:
            times = request.history_times()  # replayed by none, checked as for a new one
            check_histories(snapshot.timestamp_s, times, self.max_history_points)
            step = existing.plan(snapshot)
            if _needs_pass(existing, step, wanted):
                before_pass()
            before = existing.saved()
            restarted = existing.commit(step)
            self.store.touch(session_id or "", owner)
            return existing, set(restarted), before
        before_pass()
        session = self._from_history(request)
        restarted = session.apply(snapshot)
        if session_id is not None:
            self.store.put(session_id, session, owner)
        return session, set(restarted), None

    def _from_history(self, request: SnapshotRequest) -> Session:
        """A fresh session with the vehicles' histories replayed into it."""
        session = Session(self.config)
        histories = request.history_points()
        pasts = history_snapshots(request.snapshot, histories, self.max_history_points)
        for past in pasts:
            try:
                session.apply(past)
            except InputError as exc:
                raise InputError(
                    "vehicles.history", f"at t = {past.timestamp_s!r} s: {exc}"
                ) from exc
        return session


def _needs_pass(session: Session, step: SessionStep, wanted: list[VehicleId]) -> bool:
    """Whether answering after ``step`` takes a forward pass (not a reuse of the last):
    the same key :meth:`SessionStepper.step` looks up once the step is committed."""
    last = session.reusable
    return last is None or last.key != session.reuse_key(wanted, step)
