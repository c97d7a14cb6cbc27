"""Small random but plausible batches for the model tests (B and N kept tiny for speed)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import torch

from citf_core.batch import Batch

MakeBatch = Callable[..., Batch]


def _safety(g: torch.Generator, shape: tuple[int, ...]) -> torch.Tensor:
    """ttc in [0, 10] s, tet in [0, 3] s, tit in [0, 9] s*s, srp and drv in [0, 1] with zeros."""
    u = torch.rand(*shape, 5, generator=g)
    scale = torch.tensor([10.0, 3.0, 9.0, 1.0, 1.0])
    out = u * scale
    out[..., 3:5] = torch.where(u[..., 3:5] < 0.3, torch.zeros_like(u[..., 3:5]), out[..., 3:5])
    return out


def random_batch(batch: int = 3, agents: int = 5, seed: int = 0, history: int = 16) -> Batch:
    """Target in slot 0 at the origin now; neighbours within ~40 m; some leading steps unseen."""
    g = torch.Generator().manual_seed(seed)
    b, n, h = batch, agents, history
    t = torch.arange(h, dtype=torch.float32) * 0.2 - (h - 1) * 0.2  # seconds, 0 now
    start = torch.randn(b, n, 1, 2, generator=g) * 15.0
    start[:, 0] = 0.0
    vel = torch.randn(b, n, 1, 2, generator=g) * 2.0 + torch.tensor([12.0, 0.0])
    acc = torch.randn(b, n, 1, 2, generator=g) * 0.5
    tt = t[None, None, :, None]
    xy = start + vel * tt + 0.5 * acc * tt * tt
    kin = torch.cat([xy, (vel + acc * tt).expand(-1, -1, h, -1), acc.expand(-1, -1, h, -1)], dim=-1)
    history_mask = torch.ones(b, n, h, dtype=torch.bool)
    first_seen = torch.randint(0, h // 2, (b, n), generator=g)
    first_seen[:, 0] = 0
    history_mask &= torch.arange(h)[None, None, :] >= first_seen[..., None]
    behaviour = torch.rand(b, n, h, 18, generator=g) ** 3 * 20.0
    return Batch(
        kinematics=kin,
        safety=_safety(g, (b, n, h)),
        behaviour=behaviour,
        agent_mask=torch.ones(b, n, dtype=torch.bool),
        history_mask=history_mask,
        origin_xy_m=torch.zeros(b, 2),
        heading_rad=torch.zeros(b),
        future_xy_m=torch.cumsum(torch.full((b, 25, 2), 0.5), dim=1) * torch.tensor([5.0, 0.1]),
        future_mask=torch.ones(b, 25, dtype=torch.bool),
        lateral=torch.zeros(b, dtype=torch.long),
        longitudinal=torch.zeros(b, dtype=torch.long),
    )


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    """One intra-op thread: the 2 cores are shared, and two threads contending with other
    processes made tiny forwards ~100x slower (spin-waiting on a descheduled thread)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture
def make_batch() -> MakeBatch:
    """The batch factory, as a fixture so tests need no import path tricks."""
    return random_batch


@pytest.fixture(scope="session")
def onnx_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained scene-centric model exported with model.onnx (seed 0); tests that
    change it work on a copy."""
    from citf_core.model import build_model, export_model

    torch.manual_seed(0)
    out = tmp_path_factory.mktemp("onnx") / "scene"
    return export_model(build_model("citf-scene").eval(), out, onnx=True)
