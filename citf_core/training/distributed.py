"""torchrun / DistributedDataParallel plumbing (a no-op in a single process)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class World:
    """This process's place among the training processes."""

    rank: int = 0
    size: int = 1
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_world() -> World:
    """Join the process group torchrun set up (WORLD_SIZE > 1), else a single process.

    NCCL and one GPU per local rank when CUDA is there, gloo on the CPU otherwise.
    """
    size = int(os.environ.get("WORLD_SIZE", "1"))
    cuda = torch.cuda.is_available()
    if size <= 1:
        return World(device=torch.device("cuda" if cuda else "cpu"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if cuda:
        torch.cuda.set_device(local)
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if cuda else "gloo")
    device = torch.device(f"cuda:{local}") if cuda else torch.device("cpu")
    return World(rank=dist.get_rank(), size=dist.get_world_size(), device=device)


def shard(perm: torch.Tensor, world: World) -> torch.Tensor:
    """This rank's part of an epoch's permutation; every rank gets the same length.

    Like DistributedSampler(drop_last=True): the tail that does not divide is dropped,
    so all ranks run the same number of steps (DDP needs that to stay in lockstep).
    """
    per_rank = perm.numel() // world.size
    return perm[world.rank * per_rank : (world.rank + 1) * per_rank]


def all_mean(value: float, world: World) -> float:
    """The mean of a float over all ranks."""
    if world.size == 1:
        return value
    t = torch.tensor([value], dtype=torch.float64, device=world.device)
    dist.all_reduce(t)
    return float(t.item()) / world.size


def finish(world: World) -> None:
    """Leave the process group."""
    if world.size > 1 and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()
