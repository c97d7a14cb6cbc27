"""The bounded set of live sessions: idle TTL, and eviction of the oldest idle one."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from service.session.errors import SessionLimitError, UnknownSessionError
from service.session.session import Session


class SessionStore:
    """At most ``max_sessions`` sessions; each expires ``ttl_s`` after its last use.

    When full, a new session evicts the least recently used session idle for at least
    ``evict_idle_s``; if every session was used more recently than that, SessionLimitError.
    ``_last_used`` is kept in order of use (a touched session moves to the end; the clock
    is monotonic), so expiry and eviction read from its front instead of scanning every
    session on every request.

    Every method holds ``lock`` (reentrant): the routes that run in the thread pool (session
    GET/DELETE, /metrics) use the store while the event loop does; they hold it too while
    they read a session's contents.
    """

    def __init__(
        self,
        max_sessions: int,
        ttl_s: float,
        evict_idle_s: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.max_sessions = max_sessions
        self.ttl_s = ttl_s
        self.evict_idle_s = evict_idle_s
        self.clock = clock
        self._sessions: dict[str, Session] = {}
        self._last_used: dict[str, float] = {}
        self.evicted = 0
        self.lock = threading.RLock()

    def __len__(self) -> int:
        with self.lock:
            return len(self._sessions)

    def get(self, session_id: str) -> Session:
        """The live session ``session_id``; UnknownSessionError (404) if there is none."""
        with self.lock:
            self.expire()
            session = self._sessions.get(session_id)
        if session is None:
            raise UnknownSessionError("session_id", f"no session {session_id!r}")
        return session

    def find(self, session_id: str) -> Session | None:
        """The live session or None."""
        with self.lock:
            self.expire()
            return self._sessions.get(session_id)

    def put(self, session_id: str, session: Session) -> None:
        """Store a session built elsewhere (a resumed one) under ``session_id``."""
        with self.lock:
            if session_id not in self._sessions and len(self._sessions) >= self.max_sessions:
                self._evict_one()
            self._sessions[session_id] = session
            self.touch(session_id)

    def touch(self, session_id: str) -> None:
        """Mark the session as used now."""
        with self.lock:
            if session_id in self._sessions:
                self._last_used.pop(session_id, None)
                self._last_used[session_id] = self.clock()

    def delete(self, session_id: str) -> None:
        """Remove a session; UnknownSessionError (404) if there is none."""
        with self.lock:
            self.get(session_id)
            self._drop(session_id)

    def expire(self) -> None:
        """Drop sessions unused for longer than the TTL."""
        with self.lock:
            now = self.clock()
            while self._last_used:
                sid, last = next(iter(self._last_used.items()))
                if now - last <= self.ttl_s:
                    return
                self._drop(sid)

    def tracked_vehicles(self) -> int:
        """Vehicles tracked over all sessions."""
        with self.lock:
            return sum(len(s.tracks) for s in self._sessions.values())

    def _evict_one(self) -> None:
        now = self.clock()
        sid, last = next(iter(self._last_used.items()))  # the least recently used
        if now - last < self.evict_idle_s:
            raise SessionLimitError(
                "session_id",
                f"all {self.max_sessions} sessions are active; retry later or delete one",
            )
        self._drop(sid)
        self.evicted += 1

    def _drop(self, session_id: str) -> None:
        self._sessions.pop(session_id, None)
        self._last_used.pop(session_id, None)
