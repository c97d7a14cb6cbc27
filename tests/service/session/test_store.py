"""SessionStore: idle TTL, least-recently-used eviction, 429 when every session is busy."""

from __future__ import annotations

import pytest

from service.session.errors import SessionLimitError, UnknownSessionError
from service.session.store import SessionStore


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _store(clock: Clock, max_sessions: int = 3) -> SessionStore:
    return SessionStore(max_sessions, ttl_s=10.0, evict_idle_s=2.0, clock=clock)


def _filled(clock: Clock) -> SessionStore:
    """A full store of sessions a, b, c put at t = 0, 1, 2; the clock then reads 3."""
    store = _store(clock)
    for sid in "abc":
        store.put(sid, object())  # type: ignore[arg-type]
        clock.now += 1.0
    return store


def test_sessions_expire_after_the_ttl_from_their_last_use() -> None:
    clock = Clock()
    store = _filled(clock)
    store.touch("a")  # used at t = 3: now the most recent
    clock.now = 12.5  # b (t = 1) and c (t = 2) are past the TTL, a (t = 3) is not
    assert store.find("b") is None and store.find("c") is None
    assert store.find("a") is not None and len(store) == 1
    with pytest.raises(UnknownSessionError):
        store.get("b")


def test_a_full_store_evicts_the_least_recently_used_idle_session() -> None:
    clock = Clock()
    store = _filled(clock)
    store.touch("a")
    clock.now += 3.0
    store.put("d", object())  # type: ignore[arg-type]
    assert store.find("b") is None and store.evicted == 1
    assert all(store.find(s) is not None for s in "acd")


def test_a_full_store_of_busy_sessions_refuses_a_new_one() -> None:
    clock = Clock()
    store = _store(clock, max_sessions=2)
    store.put("a", object())  # type: ignore[arg-type]
    store.put("b", object())  # type: ignore[arg-type]
    clock.now += 1.0  # both used less than evict_idle_s ago
    with pytest.raises(SessionLimitError):
        store.put("c", object())  # type: ignore[arg-type]
    assert len(store) == 2 and store.evicted == 0
