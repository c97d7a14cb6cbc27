"""SessionStepper: a request's step of its session, refused before any change, taken back
after a refused forward pass, and reused between ticks without asking for a pass."""

from __future__ import annotations

import numpy as np
import pytest

from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig
from service.session import Session, SessionConfig, Snapshot, SnapshotRequest
from service.session.request import TimedHistory
from service.session.store import SessionStore
from service.session.tick import SessionStepper, Tick
from tests.service.session.scenes import highway

CONFIG = SessionConfig(SamplerConfig(), FeatureConfig(), max_gap_s=1.0, max_vehicles=10)
SNAPS = highway(n_vehicles=3, seconds=4.0)  # 10 Hz: every other snapshot is on a tick


class RefusedError(Exception):
    """What the test's ``before_pass`` raises (the predictor's is a 503)."""


def _refuse() -> None:
    raise RefusedError


def _allow() -> None:
    pass


def _stepper() -> SessionStepper:
    store = SessionStore(max_sessions=4, ttl_s=60.0, evict_idle_s=2.0)
    return SessionStepper(store, CONFIG, max_history_points=100)


def _step(stepper: SessionStepper, snap: Snapshot, session_id: str | None = "s") -> Tick:
    return stepper.step(SnapshotRequest(snap), session_id, "a", before_pass=_allow)


def _state(session: Session) -> tuple[object, ...]:
    return (session.snapshots, session.last_t_s, session.tick, session.generation,
            dict(session.tracks), session.features, session.reusable)  # fmt: skip


def _streamed(stepper: SessionStepper, until: int) -> Session:
    """Session "s" of owner "a" after SNAPS[:until], each pass remembered (no result)."""
    for snap in SNAPS[:until]:
        stepper.remember(_step(stepper, snap), None)
    session = stepper.store.find("s", "a")
    assert session is not None
    return session


def test_a_refused_step_changes_nothing() -> None:
    stepper = _stepper()
    session = _streamed(stepper, 30)
    was = _state(session)
    with pytest.raises(RefusedError):  # SNAPS[30] is on a tick: its answer needs a pass
        stepper.step(SnapshotRequest(SNAPS[30]), "s", "a", before_pass=_refuse)
    assert _state(session) == was
    with pytest.raises(RefusedError):  # a new session is not even made
        stepper.step(SnapshotRequest(SNAPS[0]), "new", "a", before_pass=_refuse)
    assert stepper.store.find("new", "a") is None


def test_between_ticks_the_last_pass_is_reused_without_asking() -> None:
    stepper = _stepper()
    _streamed(stepper, 31)  # SNAPS[30] is on a tick, SNAPS[31] between two
    tick = stepper.step(SnapshotRequest(SNAPS[31]), "s", "a", before_pass=_refuse)
    assert tick.hit is not None and tick.inputs.offset_s == pytest.approx(0.1)


def test_take_back_restores_the_session_and_the_snapshot_can_be_sent_again() -> None:
    stepper = _stepper()
    session = _streamed(stepper, 34)
    was = _state(session)
    tick = _step(stepper, SNAPS[34])
    assert session.snapshots == was[0] + 1 and tick.inputs.size == 3
    stepper.take_back(tick)
    assert _state(session) == was
    again = _step(stepper, SNAPS[34])  # not stale: the session is before it again
    assert again.inputs.ids == tick.inputs.ids
    assert again.inputs.inputs is not None and tick.inputs.inputs is not None
    for field in ("kinematics", "safety", "behaviour", "history_mask"):
        np.testing.assert_array_equal(
            getattr(again.inputs.inputs, field), getattr(tick.inputs.inputs, field)
        )


def test_take_back_keeps_a_later_snapshot_and_drops_a_new_session() -> None:
    stepper = _stepper()
    session = _streamed(stepper, 34)
    tick = _step(stepper, SNAPS[34])
    _step(stepper, SNAPS[35])  # committed during the first one's pass
    stepper.take_back(tick)
    assert session.last_t_s == SNAPS[35].timestamp_s
    history = tuple(TimedHistory(tuple((s.timestamp_s, s.vehicles[j]) for s in SNAPS[:20]))
                    for j in range(3))  # fmt: skip
    fresh = stepper.step(SnapshotRequest(SNAPS[20], history), "new", "a", before_pass=_allow)
    assert fresh.session.snapshots == 21 and stepper.store.find("new", "a") is fresh.session
    stepper.take_back(fresh)
    assert stepper.store.find("new", "a") is None
    stepper.take_back(_step(stepper, SNAPS[0], session_id=None))  # a throwaway: nothing to do
