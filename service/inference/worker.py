"""The one owner of the TorchScript model: a thread that runs micro-batches.

Requests hand their targets in through a bounded queue and await a future; the thread
takes the first job, gathers more for at most ``max_wait_s`` or until ``max_batch``
targets, runs one forward pass and hands each job its rows. The event loop never runs
the model, and a full queue is refused at once (the API answers 503 with Retry-After).
Every pass feeds the measured cost of forward passes (:class:`ForwardCost`), from which
:meth:`InferenceWorker.expected_wait_s` tells admission how long a new job would wait.
"""

from __future__ import annotations

import asyncio
import contextlib
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from citf_core.batch import INPUT_FIELDS, Batch
from citf_core.model import ExportedModel
from citf_core.runtime import flush_subnormals
from citf_core.scene import SceneBatch, concat_scenes
from service.inference.cost import ForwardCost

PREDICTION_FIELDS = ("mu_m", "sigma_m", "rho", "mode_prob", "lateral_prob", "longitudinal_prob")


class QueueFullError(RuntimeError):
    """The inference queue holds ``queue_size`` jobs already."""


@dataclass(frozen=True)
class InferenceResult:
    """One job's rows of the batch output (numpy, PREDICTION_FIELDS) and its timings."""

    arrays: dict[str, np.ndarray]
    queue_s: float
    inference_s: float
    batch_size: int


@dataclass
class _Job:
    batch: Batch | SceneBatch
    loop: asyncio.AbstractEventLoop
    future: asyncio.Future[InferenceResult]
    enqueued_s: float = field(default_factory=time.perf_counter)


BatchObserver = Callable[[int, float], None]


class InferenceWorker:
    """See the module docstring. ``observe(batch_size, inference_s)`` feeds the metrics."""

    def __init__(
        self,
        model: ExportedModel,
        *,
        max_batch: int,
        max_wait_s: float,
        queue_size: int,
        torch_threads: int,
        observe: BatchObserver | None = None,
    ) -> None:
        self.model = model
        self.max_batch = max_batch
        self.max_wait_s = max_wait_s
        self.torch_threads = torch_threads
        self.observe = observe
        self._queue: queue.Queue[_Job | None] = queue.Queue(maxsize=queue_size)
        self._thread = threading.Thread(target=self._run, name="citf-inference", daemon=True)
        self._carry: _Job | None = None
        self.cost = ForwardCost()
        self._running: tuple[float, int] | None = None  # (started, targets) of the pass

    @property
    def depth(self) -> int:
        """Jobs waiting in the queue."""
        return self._queue.qsize()

    @property
    def full(self) -> bool:
        """The queue holds ``queue_size`` jobs: a submit now would be refused."""
        return self._queue.full()

    def expected_wait_s(self, targets_ahead: int) -> float:
        """Seconds before a job submitted now starts its forward pass: what is left of the
        pass in progress, then passes for ``targets_ahead`` rows (those of the requests
        admitted before it, the running pass's among them), at the measured cost."""
        running, left = self._running, 0.0
        if running is not None:
            started, n = running
            spent = time.perf_counter() - started
            left = max(0.0, self.cost.seconds(n, self.max_batch) - spent)
            targets_ahead -= n
        return left + self.cost.seconds(targets_ahead, self.max_batch)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Finish queued jobs, then end the thread."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout=10)

    async def submit(self, batch: Batch | SceneBatch) -> InferenceResult:
        """Queue a batch (of the model's input form) and wait for its rows, one per
        target; QueueFullError when the queue is full."""
        loop = asyncio.get_running_loop()
        job = _Job(batch, loop, loop.create_future())
        try:
            self._queue.put_nowait(job)
        except queue.Full as exc:
            raise QueueFullError("inference queue is full") from exc
        return await job.future

    def _run(self) -> None:
        torch.set_num_threads(self.torch_threads)
        flush_subnormals()  # before the first fork: the inter-op threads inherit it
        while True:
            jobs = self._gather()
            if not jobs:
                return
            try:
                self._execute(jobs)
            except Exception as exc:  # the thread must outlive any one batch
                for job in jobs:
                    _fail(job, exc)

    def _gather(self) -> list[_Job]:
        first = self._carry or self._queue.get()
        self._carry = None
        if first is None:
            return []
        jobs, n = [first], first.batch.size
        deadline = time.perf_counter() + self.max_wait_s
        while n < self.max_batch:
            try:
                job = self._queue.get(timeout=max(0.0, deadline - time.perf_counter()))
            except queue.Empty:
                break
            if job is None:
                self._queue.put(None)  # stop after this batch
                break
            if n + job.batch.size > self.max_batch:
                self._carry = job
                break
            jobs.append(job)
            n += job.batch.size
        return jobs

    def _execute(self, jobs: list[_Job]) -> None:
        """One forward pass for the jobs; any exception fails them all (see _run)."""
        started = time.perf_counter()
        batch = _concat([j.batch for j in jobs])
        self._running = (started, batch.size)
        try:
            pred = self.model.predict(batch)
        finally:
            self._running = None
        arrays = {name: getattr(pred, name).numpy() for name in PREDICTION_FIELDS}
        inference_s = time.perf_counter() - started
        self.cost.observe(batch.size, inference_s)
        if self.observe is not None:
            self.observe(batch.size, inference_s)
        start = 0
        for job in jobs:
            rows = slice(start, start + job.batch.size)
            start += job.batch.size
            # a copy when the batch is shared: a session keeps its rows for reuse, and a
            # view would keep every other job's rows alive with them
            own = {k: v[rows].copy() if len(jobs) > 1 else v for k, v in arrays.items()}
            result = InferenceResult(own, started - job.enqueued_s, inference_s, batch.size)
            with contextlib.suppress(RuntimeError):  # that request's loop is gone; go on
                job.loop.call_soon_threadsafe(_set_result, job.future, result)


def _concat(batches: list[Batch | SceneBatch]) -> Batch | SceneBatch:
    """One forward pass's input: windows stacked, or scenes side by side (block-diagonal
    neighbour tables)."""
    if len(batches) == 1:
        return batches[0]
    scenes = [b for b in batches if isinstance(b, SceneBatch)]
    if scenes:
        if len(scenes) != len(batches):
            raise ValueError("a micro-batch mixes scenes and windows")
        return concat_scenes(scenes)
    return Batch(**{n: torch.cat([getattr(b, n) for b in batches]) for n in INPUT_FIELDS})


def _fail(job: _Job, exc: BaseException) -> None:
    """Hand ``exc`` to the job's request; a closed event loop has nobody left to tell."""
    with contextlib.suppress(RuntimeError):
        job.loop.call_soon_threadsafe(_set_exception, job.future, exc)


def _set_result(future: asyncio.Future[InferenceResult], result: InferenceResult) -> None:
    if not future.done():
        future.set_result(result)


def _set_exception(future: asyncio.Future[InferenceResult], exc: BaseException) -> None:
    if not future.done():
        future.set_exception(exc)
