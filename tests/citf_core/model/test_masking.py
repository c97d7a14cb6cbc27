"""Padding neighbour slots, or permuting neighbours, must not change a prediction."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from citf_core.batch import Batch
from citf_core.model import CITF, CITFConfig, LSTMBaseline, LSTMBaselineConfig, predict

TOL = 1e-5


def _pad(batch: Batch, extra: int) -> Batch:
    """Append ``extra`` padded slots holding garbage, NaN included (agent_mask False)."""
    b, _, h, _ = batch.kinematics.shape

    def junk(x: torch.Tensor) -> torch.Tensor:
        pad = torch.randn(b, extra, h, x.shape[-1]) * 100.0
        pad[:, 0, 3] = float("nan")
        return torch.cat([x, pad], dim=1)

    return replace(
        batch,
        kinematics=junk(batch.kinematics),
        safety=junk(batch.safety),
        behaviour=junk(batch.behaviour),
        agent_mask=torch.cat([batch.agent_mask, torch.zeros(b, extra, dtype=torch.bool)], dim=1),
        history_mask=torch.cat([batch.history_mask, torch.rand(b, extra, h) > 0.5], dim=1),
    )


def _permute(batch: Batch, order: list[int]) -> Batch:
    idx = torch.tensor([0, *order])
    return replace(
        batch,
        kinematics=batch.kinematics[:, idx],
        safety=batch.safety[:, idx],
        behaviour=batch.behaviour[:, idx],
        agent_mask=batch.agent_mask[:, idx],
        history_mask=batch.history_mask[:, idx],
    )


def _max_diff(model: torch.nn.Module, a: Batch, b: Batch) -> float:
    with torch.no_grad():
        pa, pb = predict(model, a), predict(model, b)
    return max(
        float((x - y).abs().max())
        for x, y in zip(
            (pa.mu_m, pa.sigma_m, pa.rho, pa.mode_prob),
            (pb.mu_m, pb.sigma_m, pb.rho, pb.mode_prob),
            strict=True,
        )
    )


MODELS = {
    "citf": lambda: CITF(CITFConfig()),
    "citf-D": lambda: CITF(CITFConfig.ablation("D")),
    "citf-B": lambda: CITF(CITFConfig.ablation("B")),
    "lstm": lambda: LSTMBaseline(LSTMBaselineConfig()),
}


@pytest.mark.parametrize("name", sorted(MODELS))
def test_padding_neighbours_changes_nothing(name: str, make_batch) -> None:
    torch.manual_seed(0)
    model = MODELS[name]().eval()
    batch = make_batch(batch=3, agents=4, seed=2)
    assert _max_diff(model, batch, _pad(batch, 3)) < TOL


@pytest.mark.parametrize("name", sorted(MODELS))
def test_permuting_neighbours_changes_nothing(name: str, make_batch) -> None:
    torch.manual_seed(0)
    model = MODELS[name]().eval()
    batch = make_batch(batch=3, agents=5, seed=3)
    assert _max_diff(model, batch, _permute(batch, [3, 1, 4, 2])) < TOL


def test_neighbours_do_matter(make_batch) -> None:
    """The invariance tests would pass for a model blind to neighbours; this one would not."""
    torch.manual_seed(0)
    model = CITF(CITFConfig()).eval()
    batch = make_batch(batch=3, agents=4, seed=2)
    moved = replace(
        batch, kinematics=batch.kinematics + torch.tensor([0, 3.0, 3.0, 3.0])[None, :, None, None]
    )
    assert _max_diff(model, batch, moved) > 1e-4
