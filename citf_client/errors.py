"""The one exception of the typed calls: the service refused, or could not be reached."""

from __future__ import annotations

from typing import Any


class CitfError(Exception):
    """``status`` None: no answer (refused connection, closed socket, timeout).

    Otherwise the service's error body (docs/service.md, Errors): ``kind``, ``field``
    (``vehicles[3].x``, ``timestamp``, ...) and ``message``.
    """

    def __init__(self, status: int | None, message: str, kind: str = "", field: str = "") -> None:
        super().__init__(f"{status if status is not None else 'no answer'}: {message}")
        self.status, self.message, self.kind, self.field = status, message, kind, field

    @classmethod
    def from_answer(cls, status: int | None, body: dict[str, Any] | None, error: str) -> CitfError:
        """From a failed answer: the error body when there is one, else the status alone."""
        detail = (body or {}).get("error")
        if isinstance(detail, dict):
            return cls(status, str(detail.get("message", "")), str(detail.get("kind", "")),
                       str(detail.get("field", "")))  # fmt: skip
        return cls(status, error or "no error body (a proxy's page?)")
