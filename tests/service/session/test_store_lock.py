"""SessionStore: every method waits for the store's lock (routes use it from the thread pool)."""

from __future__ import annotations

import threading
from collections.abc import Callable

import pytest

from service.session.store import SessionStore

CALLS: dict[str, Callable[[SessionStore], object]] = {
    "len": len,
    "get": lambda s: s.get("a"),
    "find": lambda s: s.find("a"),
    "put": lambda s: s.put("b", object()),  # type: ignore[arg-type]
    "touch": lambda s: s.touch("a"),
    "delete": lambda s: s.delete("a"),
    "expire": lambda s: s.expire(),
    "tracked_vehicles": lambda s: s.tracked_vehicles(),
}


class _Tracked:
    def __init__(self) -> None:
        self.tracks = {1: None, 2: None}


@pytest.mark.parametrize("name", list(CALLS))
def test_every_method_waits_for_the_lock(name: str) -> None:
    store = SessionStore(4, ttl_s=10.0, evict_idle_s=1.0)
    store.put("a", _Tracked())  # type: ignore[arg-type]
    done = threading.Event()

    def call() -> None:
        CALLS[name](store)
        done.set()

    thread = threading.Thread(target=call)
    with store.lock:
        thread.start()
        assert not done.wait(0.2), f"{name} ran while another thread held the lock"
    thread.join(5)
    assert done.is_set()


def test_the_lock_is_reentrant_for_a_reader_holding_it() -> None:
    store = SessionStore(4, ttl_s=10.0, evict_idle_s=1.0)
    store.put("a", _Tracked())  # type: ignore[arg-type]
    with store.lock:
        assert store.get("a").tracks and store.tracked_vehicles() == 2 and len(store) == 1
