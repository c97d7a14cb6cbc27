"""Two CPU processes (gloo) train one short epoch and end with identical weights."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import torch

WORKER = """
import sys
from pathlib import Path
import torch
from citf_core.sampling.shards import load_split
from citf_core.training import TrainConfig, Trainer, new_model
from citf_core.training.distributed import finish, init_world
from tests.citf_core.training.conftest import TINY_CITF

data, out = Path(sys.argv[1]), Path(sys.argv[2])
world = init_world()
torch.set_num_threads(1)
cfg = TrainConfig(epochs=2, batch_size=8, seed=5, mse_pretrain_epochs=1)
train, val = load_split(data, "train"), load_split(data, "val")
trainer = Trainer(new_model(cfg, TINY_CITF, train), cfg, out, world, {})
trainer.fit(train, val)
state = {"state": trainer.model.state_dict(), "steps": trainer.step}
torch.save(state, out / f"rank{world.rank}.pt")
finish(world)
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_two_gloo_ranks_stay_in_sync(samples_dir: Path, tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[3]
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    port, procs = _free_port(), []
    for rank in range(2):
        env = {
            **os.environ,
            "WORLD_SIZE": "2",
            "RANK": str(rank),
            "LOCAL_RANK": str(rank),
            "MASTER_ADDR": "127.0.0.1",
            "MASTER_PORT": str(port),
            "PYTHONPATH": str(root),
        }
        cmd = [sys.executable, str(script), str(samples_dir), str(tmp_path)]
        procs.append(subprocess.Popen(cmd, env=env, cwd=root, stderr=subprocess.PIPE, text=True))
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-3000:]
    a, b = (torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in range(2))
    assert a["steps"] == b["steps"] > 0
    for name, value in a["state"].items():
        torch.testing.assert_close(value, b["state"][name], rtol=0, atol=0, msg=name)
    assert (tmp_path / "last.pt").exists()  # only rank 0 writes checkpoints
