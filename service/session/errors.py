"""Errors the session layer raises; the API maps each to one HTTP status."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input (422 unless ``status`` says otherwise); ``field`` names where, e.g.
    ``vehicles[3].id``."""

    kind = "invalid_input"
    status = 422

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class StaleTimestampError(InputError):
    """A snapshot not after the session's last one (409, session unchanged)."""

    kind = "stale_timestamp"
    status = 409


class TooLargeError(InputError):
    """More vehicles or history points than allowed (413)."""

    kind = "too_large"
    status = 413


class UnknownSessionError(InputError):
    """GET/DELETE of a session that does not exist (404)."""

    kind = "unknown_session"
    status = 404


class SessionLimitError(InputError):
    """Every session slot holds an active stream (429)."""

    kind = "too_many_sessions"
    status = 429
