"""Latency-bounded admission: a request whose expected wait exceeds the deadline is
refused (503, ``Retry-After``) before any of its work runs.

A request waits in two places: for the one thread of session steps and renderings (a
:class:`TimedExecutor`), and for the model (:meth:`InferenceWorker.expected_wait_s`:
what is left of the pass in progress, then the measured cost of the targets ahead). The
expected wait adds both, for every request admitted and not yet answered: counting those,
not only the queues, covers requests between the two stages, and a request being rendered
is counted too, so the estimate errs on the side of refusing.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from service.inference.cost import ForwardCost
from service.inference.worker import InferenceWorker
from service.session.errors import InputError

JOBS_PER_REQUEST = 2  # its session step and its rendering


class OverloadedError(InputError):
    """The expected wait is over the deadline (503 with ``Retry-After``)."""

    kind = "overloaded"
    status = 503

    def __init__(self, wait_s: float, deadline_s: float, retry_after_s: int) -> None:
        super().__init__(
            "body",
            f"the expected wait ({1e3 * wait_s:.0f} ms) exceeds the deadline "
            f"({1e3 * deadline_s:.0f} ms); retry after a moment",
        )
        self.headers = {"Retry-After": str(retry_after_s)}


class TimedExecutor(ThreadPoolExecutor):
    """A one-thread executor that measures the CPU time of its jobs (not how long they
    wait, nor the GIL waits of a busy process, which would make refusing requests raise
    the estimate and refuse more): ``cost.per_target_s()`` is then seconds per job."""

    def __init__(self, thread_name_prefix: str) -> None:
        super().__init__(max_workers=1, thread_name_prefix=thread_name_prefix)
        self.cost = ForwardCost(window=32, skip=0)

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        def timed() -> Any:
            started = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.cost.observe(1, time.thread_time() - started)

        return super().submit(timed)


class Admission:
    """Admits requests while the expected wait is within ``deadline_s`` (event loop only:
    the counts of admitted work are not locked)."""

    def __init__(
        self,
        worker: InferenceWorker,
        steps: TimedExecutor,
        deadline_s: float,
        retry_after_s: int,
    ) -> None:
        self.worker = worker
        self.steps = steps
        self.deadline_s = deadline_s
        self.retry_after_s = retry_after_s
        self.targets_admitted = 0  # of requests admitted and not yet answered
        self.requests_admitted = 0

    def expected_wait_s(self) -> float:
        """Seconds a request admitted now would wait for the work admitted before it."""
        jobs = JOBS_PER_REQUEST * self.requests_admitted
        steps_s = self.steps.cost.seconds(jobs)
        return steps_s + self.worker.expected_wait_s(self.targets_admitted)

    def check(self) -> None:
        """OverloadedError when the wait before a request admitted now is over the
        deadline."""
        wait_s = self.expected_wait_s()
        if wait_s > self.deadline_s:
            raise OverloadedError(wait_s, self.deadline_s, self.retry_after_s)

    @contextlib.contextmanager
    def admit(self, targets: int) -> Iterator[None]:
        """Hold the request's share of the work while it runs; OverloadedError, at once,
        when the wait before it is over the deadline."""
        self.check()
        self.targets_admitted += targets
        self.requests_admitted += 1
        try:
            yield
        finally:
            self.targets_admitted -= targets
            self.requests_admitted -= 1
