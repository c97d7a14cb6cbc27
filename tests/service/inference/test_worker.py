"""The inference thread outlives a failing batch: its requests fail, the next one is served."""

from __future__ import annotations

import asyncio

import pytest
import torch

from citf_core.batch import Batch
from citf_core.model import ExportedModel
from service.inference import InferenceWorker


def _batch(rows: int = 2) -> Batch:
    n, h = 3, 16
    return Batch(
        kinematics=torch.zeros(rows, n, h, 6),
        safety=torch.zeros(rows, n, h, 5),
        behaviour=torch.zeros(rows, n, h, 18),
        agent_mask=torch.ones(rows, n, dtype=torch.bool),
        history_mask=torch.ones(rows, n, h, dtype=torch.bool),
        origin_xy_m=torch.zeros(rows, 2),
        heading_rad=torch.zeros(rows),
    )


def test_a_failure_after_the_forward_pass_fails_the_job_not_the_thread(model) -> None:
    calls: list[int] = []

    def observe(size: int, seconds: float) -> None:
        calls.append(size)
        if len(calls) == 1:
            raise RuntimeError("metrics backend down")

    worker = InferenceWorker(
        model, max_batch=8, max_wait_s=0.0, queue_size=4, torch_threads=1, observe=observe
    )
    worker.start()

    async def run() -> None:
        with pytest.raises(RuntimeError, match="metrics backend down"):
            await asyncio.wait_for(worker.submit(_batch()), 30)
        result = await asyncio.wait_for(worker.submit(_batch(3)), 30)
        assert result.arrays["mu_m"].shape[0] == 3

    try:
        asyncio.run(run())
        assert worker.alive and calls == [2, 3]
    finally:
        worker.stop()


def test_the_inference_thread_flushes_subnormals_before_it_runs_the_model(
    model, monkeypatch
) -> None:
    import threading

    import service.inference.worker as worker_module

    threads: list[str] = []
    monkeypatch.setattr(
        worker_module, "flush_subnormals", lambda: threads.append(threading.current_thread().name)
    )
    worker = InferenceWorker(model, max_batch=8, max_wait_s=0.0, queue_size=4, torch_threads=1)
    worker.start()
    try:
        result = asyncio.run(asyncio.wait_for(worker.submit(_batch()), 30))
        assert result.arrays["mu_m"].shape[0] == 2
    finally:
        worker.stop()
    assert threads == ["citf-inference"]


def test_the_settings_are_passed_by_name(model: ExportedModel) -> None:
    # max_wait_s and the counts beside it would swap silently if passed by position
    with pytest.raises(TypeError):
        InferenceWorker(model, 8, 0.0, 4, 1)  # type: ignore[call-arg]
