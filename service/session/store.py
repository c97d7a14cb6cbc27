"""The bounded set of live sessions: idle TTL, eviction of the oldest idle one, owners."""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable

from service.session.errors import SessionLimitError, UnknownSessionError
from service.session.session import Session

# (owner, session id): every tenant has its own namespace of session ids, so one tenant
# can neither reach another's session nor learn that an id is taken
SessionKey = tuple[str, str]
OPEN_OWNER = "open"  # the one tenant of the open mode (no keys configured)
OwnerLimit = Callable[[str], "int | None"]


def _no_limit(owner: str) -> int | None:
    return None


class SessionStore:
    """At most ``max_sessions`` sessions; each expires ``ttl_s`` after its last use.

    When full, a new session evicts the least recently used session idle for at least
    ``evict_idle_s``; if every session was used more recently than that, SessionLimitError.
    An owner (tenant) holds at most ``owner_limit(owner)`` sessions (None: no own limit);
    past it, its own least recently used idle session makes room, never another owner's.
    ``_last_used`` is kept in order of use (a touched session moves to the end; the clock
    is monotonic), so expiry and eviction read from its front instead of scanning every
    session on every request.

    Every method holds ``lock`` (reentrant): the routes that run in the thread pool (session
    GET/DELETE, /metrics) use the store while the event loop does; they hold it too while
    they read a session's contents. A session is found only under the owner that put it.
    """

    def __init__(
        self,
        max_sessions: int,
        ttl_s: float,
        evict_idle_s: float,
        clock: Callable[[], float] = time.monotonic,
        owner_limit: OwnerLimit = _no_limit,
    ) -> None:
        self.max_sessions = max_sessions
        self.ttl_s = ttl_s
        self.evict_idle_s = evict_idle_s
        self.clock = clock
        self.owner_limit = owner_limit
        self._sessions: dict[SessionKey, Session] = {}
        self._last_used: dict[SessionKey, float] = {}
        self._owned: Counter[str] = Counter()
        self.evicted = 0
        self.lock = threading.RLock()

    def __len__(self) -> int:
        with self.lock:
            return len(self._sessions)

    def get(self, session_id: str, owner: str = OPEN_OWNER) -> Session:
        """The owner's live session ``session_id``; UnknownSessionError (404) if it has
        none of that id (another owner's session of that id included)."""
        session = self.find(session_id, owner)
        if session is None:
            raise UnknownSessionError("session_id", f"no session {session_id!r}")
        return session

    def find(self, session_id: str, owner: str = OPEN_OWNER) -> Session | None:
        """The owner's live session or None."""
        with self.lock:
            self.expire()
            return self._sessions.get((owner, session_id))

    def put(self, session_id: str, session: Session, owner: str = OPEN_OWNER) -> None:
        """Store a session built elsewhere (a resumed one) under ``session_id`` for
        ``owner``; SessionLimitError (429) when the owner's or the store's limit is reached
        and no session may be evicted to make room."""
        key = (owner, session_id)
        with self.lock:
            if key not in self._sessions:
                limit = self.owner_limit(owner)
                if limit is not None and self._owned[owner] >= limit:
                    self._evict_one(owner, f"all {limit} sessions of this key are active")
                if len(self._sessions) >= self.max_sessions:
                    self._evict_one(None, f"all {self.max_sessions} sessions are active")
                self._owned[owner] += 1
            self._sessions[key] = session
            self.touch(session_id, owner)

    def touch(self, session_id: str, owner: str = OPEN_OWNER) -> None:
        """Mark the session as used now."""
        key = (owner, session_id)
        with self.lock:
            if key in self._sessions:
                self._last_used.pop(key, None)
                self._last_used[key] = self.clock()

    def delete(self, session_id: str, owner: str = OPEN_OWNER) -> None:
        """Remove the owner's session; UnknownSessionError (404) if it has none."""
        with self.lock:
            self.get(session_id, owner)
            self._drop((owner, session_id))

    def expire(self) -> None:
        """Drop sessions unused for longer than the TTL."""
        with self.lock:
            now = self.clock()
            while self._last_used:
                key, last = next(iter(self._last_used.items()))
                if now - last <= self.ttl_s:
                    return
                self._drop(key)

    def tracked_vehicles(self) -> int:
        """Vehicles tracked over all sessions."""
        with self.lock:
            return sum(len(s.tracks) for s in self._sessions.values())

    def owners(self) -> dict[str, int]:
        """Live sessions per owner."""
        with self.lock:
            self.expire()
            return {owner: n for owner, n in self._owned.items() if n}

    def _evict_one(self, owner: str | None, full: str) -> None:
        """Drop the least recently used session (of ``owner``, or of anyone) if it is idle
        long enough, else SessionLimitError."""
        now = self.clock()
        for key, last in self._last_used.items():  # least recently used first
            if owner is not None and key[0] != owner:
                continue
            if now - last < self.evict_idle_s:
                break
            self._drop(key)
            self.evicted += 1
            return
        raise SessionLimitError("session_id", f"{full}; retry later or delete one")

    def _drop(self, key: SessionKey) -> None:
        if self._sessions.pop(key, None) is not None:
            self._owned[key[0]] -= 1
        self._last_used.pop(key, None)
