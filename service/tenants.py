"""Tenants: API keys (bearer tokens) stored as SHA-256 hashes, and per-tenant rate limits.

A key file (and ``CITF_API_KEYS``) holds a JSON list of ``{"name", "sha256"}`` entries,
optionally with ``max_sessions`` and ``rate_per_s``. The name is the tenant: it owns the
sessions its keys create and labels its metrics; keys sharing a name are one tenant (two
keys during a rotation). The file is read again whenever its modification time changes,
so keys rotate without a restart; a file that no longer parses keeps the last good keys.
No key configured at all is the open mode: one tenant, ``open``, without limits.
No web imports: the API maps the errors below to their HTTP answers.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from service.session.errors import InputError
from service.session.store import OPEN_OWNER

log = logging.getLogger("citf.service")

OPEN_TENANT = OPEN_OWNER


class KeyEntry(BaseModel):
    """One key of the key file: its tenant's name, the SHA-256 (hex) of the key, and
    optional limits of that tenant (else the settings' defaults)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=r"^[A-Za-z0-9._-]{1,64}$")
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    max_sessions: int | None = Field(None, ge=1)
    rate_per_s: float | None = Field(None, gt=0)


KEY_LIST: TypeAdapter[list[KeyEntry]] = TypeAdapter(list[KeyEntry])


@dataclass(frozen=True)
class Tenant:
    """Who a request is: ``name`` (owner of its sessions, metric label), its session limit
    and its request rate (None: unlimited, the open mode)."""

    name: str
    max_sessions: int | None
    rate_per_s: float | None


@dataclass(frozen=True)
class Defaults:
    """Limits of a tenant whose entries give none."""

    max_sessions: int
    rate_per_s: float


class UnauthorizedError(InputError):
    """No bearer key, or one that is not configured (401 with ``WWW-Authenticate``)."""

    kind = "unauthorized"
    status = 401

    def __init__(self, message: str) -> None:
        super().__init__("authorization", message)
        self.headers = {"WWW-Authenticate": "Bearer"}


class RateLimitError(InputError):
    """The tenant sent more requests than its rate allows (429 with ``Retry-After``)."""

    kind = "rate_limited"
    status = 429

    def __init__(self, retry_after_s: float) -> None:
        super().__init__("authorization", "this key's request rate is exceeded; retry later")
        self.headers = {"Retry-After": str(max(1, math.ceil(retry_after_s)))}


def hash_key(key: str) -> str:
    """The hex SHA-256 of a key, as the key file stores it."""
    return hashlib.sha256(key.encode()).hexdigest()


def parse_keys(text: str, where: str) -> list[KeyEntry]:
    """The entries of a key list (JSON); ValueError naming ``where`` and the field."""
    try:
        entries = KEY_LIST.validate_json(text)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first["loc"]) or "the list"
        raise ValueError(f"{where}: {loc}: {first['msg']}") from exc
    hashes = [e.sha256 for e in entries]
    if len(set(hashes)) != len(hashes):
        raise ValueError(f"{where}: the same key hash is listed twice")
    return entries


def read_key_file(path: Path) -> list[KeyEntry]:
    try:
        return parse_keys(path.read_text(), str(path))
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the key file: {exc}") from exc


class KeyRing:
    """The configured keys; :meth:`authenticate` turns an ``Authorization`` header into a
    Tenant. With a ``file`` its entries are re-read when its mtime changes."""

    def __init__(self, entries: list[KeyEntry], file: Path | None, defaults: Defaults) -> None:
        self.file = file
        self.defaults = defaults
        self._fixed = entries
        self._stamp = _stamp(file) if file is not None else None
        self._entries = entries + (read_key_file(file) if file is not None else [])
        self._tenants = _tenants(self._entries, defaults)

    @property
    def open(self) -> bool:
        """No key is configured: every request is the ``open`` tenant."""
        return self.file is None and not self._fixed

    def authenticate(self, authorization: str | None) -> Tenant:
        """The tenant of ``Bearer KEY``; UnauthorizedError for none or an unknown key."""
        if self.open:
            return Tenant(OPEN_TENANT, None, None)
        self._reload_if_changed()
        scheme, _, key = (authorization or "").partition(" ")
        if scheme.lower() != "bearer" or not key.strip():
            raise UnauthorizedError("send Authorization: Bearer <key>")
        digest, found = hash_key(key.strip()), None
        for entry in self._entries:  # no early exit: the time does not depend on which
            if hmac.compare_digest(digest, entry.sha256):
                found = entry
        if found is None:
            raise UnauthorizedError("this key is not known")
        return self._tenants[found.name]

    def max_sessions(self, owner: str) -> int | None:
        """The session limit of the tenant ``owner`` (the store's owner limit)."""
        tenant = self._tenants.get(owner)
        return tenant.max_sessions if tenant is not None else None

    def _reload_if_changed(self) -> None:
        if self.file is None:
            return
        stamp = _stamp(self.file)
        if stamp == self._stamp:
            return
        self._stamp = stamp
        try:
            entries = self._fixed + read_key_file(self.file)
            tenants = _tenants(entries, self.defaults)
        except ValueError as exc:  # keep serving with the keys that were good
            log.error("citf: key file not reloaded, the previous keys stay: %s", exc)
            return
        self._entries, self._tenants = entries, tenants
        log.warning("citf: key file %s reloaded: %d keys", self.file, len(entries))


def _stamp(path: Path) -> tuple[int, int] | None:
    """(mtime in ns, size) of the file, None when it cannot be read."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def _tenants(entries: list[KeyEntry], defaults: Defaults) -> dict[str, Tenant]:
    """One Tenant per name; ValueError when entries of one name give different limits."""
    out: dict[str, Tenant] = {}
    for e in entries:
        tenant = Tenant(
            e.name,
            e.max_sessions if e.max_sessions is not None else defaults.max_sessions,
            e.rate_per_s if e.rate_per_s is not None else defaults.rate_per_s,
        )
        if out.setdefault(e.name, tenant) != tenant:
            raise ValueError(f"the keys of tenant {e.name!r} give different limits")
    return out


class RateLimiter:
    """A token bucket per tenant: ``rate_per_s`` tokens a second, at most ``burst_s``
    seconds' worth saved up (and at least one token)."""

    def __init__(self, burst_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.burst_s = burst_s
        self.clock = clock
        self._buckets: dict[str, tuple[float, float]] = {}  # name -> (tokens, at)

    def take(self, tenant: Tenant) -> None:
        """Spend one token of the tenant; RateLimitError when it has none left."""
        rate = tenant.rate_per_s
        if rate is None:
            return
        capacity = max(1.0, rate * self.burst_s)
        now = self.clock()
        tokens, at = self._buckets.get(tenant.name, (capacity, now))
        tokens = min(capacity, tokens + (now - at) * rate)
        if tokens < 1.0:
            self._buckets[tenant.name] = (tokens, now)
            raise RateLimitError((1.0 - tokens) / rate)
        self._buckets[tenant.name] = (tokens - 1.0, now)
