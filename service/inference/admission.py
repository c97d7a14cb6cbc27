"""Latency-bounded admission: a request whose expected wait exceeds the deadline is
refused (503, ``Retry-After``) before any of its work runs.

The expected wait is the inference worker's (:meth:`InferenceWorker.expected_wait_s`):
what is left of the forward pass in progress, then the measured cost of passes for the
targets of every request admitted and not yet answered. Counting those, not only the
queue, covers requests still in their session step, which reach the queue later; a
request being rendered is counted too, so the estimate errs on the side of refusing.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from service.inference.worker import InferenceWorker
from service.session.errors import InputError


class OverloadedError(InputError):
    """The expected wait for the model is over the deadline (503 with ``Retry-After``)."""

    kind = "overloaded"
    status = 503

    def __init__(self, wait_s: float, deadline_s: float, retry_after_s: int) -> None:
        super().__init__(
            "body",
            f"the expected wait for the model ({1e3 * wait_s:.0f} ms) exceeds the deadline "
            f"({1e3 * deadline_s:.0f} ms); retry after a moment",
        )
        self.headers = {"Retry-After": str(retry_after_s)}


class Admission:
    """Admits requests while the expected wait is within ``deadline_s`` (event loop only:
    the count of admitted targets is not locked)."""

    def __init__(self, worker: InferenceWorker, deadline_s: float, retry_after_s: int) -> None:
        self.worker = worker
        self.deadline_s = deadline_s
        self.retry_after_s = retry_after_s
        self.targets_admitted = 0  # of requests admitted and not yet answered

    def expected_wait_s(self) -> float:
        return self.worker.expected_wait_s(self.targets_admitted)

    @contextlib.contextmanager
    def admit(self, targets: int) -> Iterator[None]:
        """Hold ``targets`` rows of model work while the request runs; OverloadedError, at
        once, when the wait before them is over the deadline."""
        wait_s = self.expected_wait_s()
        if wait_s > self.deadline_s:
            raise OverloadedError(wait_s, self.deadline_s, self.retry_after_s)
        self.targets_admitted += targets
        try:
            yield
        finally:
            self.targets_admitted -= targets
