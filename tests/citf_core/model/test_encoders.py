"""The GCN's normalised adjacency and the priority module's pooled inputs, by hand."""

from __future__ import annotations

import math

import torch

from citf_core.model.priority import priority_inputs
from citf_core.model.safety import normalized_adjacency


def test_normalized_adjacency_on_three_agents() -> None:
    # agents at x = 0, 10, 100 m: 0 and 1 within r = 50, 2 isolated; one step
    xy = torch.tensor([[[[0.0, 0.0]], [[10.0, 0.0]], [[100.0, 0.0]]]])  # (1, 3, 1, 2)
    a_hat = normalized_adjacency(xy, torch.ones(1, 3, 1, dtype=torch.bool), 50.0, 1.0)[0, 0]
    expected = torch.tensor([[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]])
    assert torch.allclose(a_hat, expected)


def test_adjacency_ignores_unobserved_agents_and_uses_lambda() -> None:
    xy = torch.zeros(1, 2, 1, 2)
    xy[0, 1, 0, 0] = 5.0
    valid = torch.tensor([[[True], [False]]])
    a_hat = normalized_adjacency(xy, valid, 50.0, 2.0)[0, 0]
    assert torch.allclose(a_hat, torch.eye(2))
    both = normalized_adjacency(xy, torch.ones(1, 2, 1, dtype=torch.bool), 50.0, 2.0)[0, 0]
    assert math.isclose(float(both[0, 1]), 1.0 / 3.0, rel_tol=1e-6)  # 1 / sqrt(3 * 3)


def test_priority_inputs_relative_and_absolute() -> None:
    kin = torch.zeros(1, 2, 3, 6)
    kin[0, 0, :, 0] = torch.tensor([0.0, 1.0, 3.0])  # target x
    kin[0, 1, :, 0] = torch.tensor([10.0, 10.0, 10.0])  # neighbour x
    valid = torch.tensor([[[True, True, True], [False, True, True]]])
    rel = priority_inputs(kin, valid, relative=True)
    assert rel.shape == (1, 2, 3, 12)
    assert torch.equal(rel[0, 0, :, 0], torch.tensor([0.0, 1.0, 2.0]))  # S: first differences
    assert torch.equal(rel[0, 1, :, 0], torch.tensor([0.0, 0.0, 0.0]))  # no diff across a gap
    assert torch.equal(rel[0, 1, :, 6], torch.tensor([0.0, 9.0, 7.0]))  # P: minus target
    absolute = priority_inputs(kin, valid, relative=False)
    assert torch.equal(absolute[0, 1, :, 6], torch.tensor([0.0, 10.0, 10.0]))
