"""The analytic FLOP counts of recurrent layers and attention, on hand-sized modules."""

from __future__ import annotations

import torch
from torch import nn

from citf_core.model import build_model
from citf_core.model.flops import forward_flops
from citf_core.model.gru_pair import grus_apart, pairing_on
from citf_core.model.layers import MultiHeadAttention
from tests.citf_core.model.conftest import random_batch


class _Wrap(nn.Module):
    def __init__(self, rnn: nn.Module) -> None:
        super().__init__()
        self.rnn = rnn

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.rnn(x)[0]


def test_lstm_and_gru_are_counted_analytically() -> None:
    x = torch.randn(3, 7, 4)  # S=3 sequences, T=7 steps, input 4
    lstm = forward_flops(_Wrap(nn.LSTM(4, 8, batch_first=True)), [x])
    gru = forward_flops(_Wrap(nn.GRU(4, 8, batch_first=True)), [x])
    assert lstm.recurrent == 2 * 3 * 7 * 4 * 8 * (4 + 8)
    assert gru.recurrent == 2 * 3 * 7 * 3 * 8 * (4 + 8)
    assert lstm.matmul == 0 and gru.matmul == 0  # no double count of what the counter saw


def test_attention_and_linears_are_counted() -> None:
    s, t, c = 5, 6, 8
    attn = MultiHeadAttention(c, c, c, c, heads=2)
    x = torch.randn(s, t, c)
    flops = forward_flops(attn, [x, x, x, torch.ones(s, t, dtype=torch.bool)])
    assert flops.matmul == 4 * 2 * s * t * c * c  # q, k, v and output projections
    assert flops.attention == 2 * (s * 2) * t * t * (4 + 4)
    assert flops.total == flops.matmul + flops.attention


def test_paired_grus_are_counted_apart() -> None:
    model = build_model("citf").eval()
    b = random_batch(2, 3)
    x = [b.kinematics, b.safety, b.behaviour, b.agent_mask, b.history_mask]
    flops = forward_flops(model, x)
    assert pairing_on()  # counted apart, then paired again
    with grus_apart():
        apart = forward_flops(model, x)
        assert not pairing_on()  # and left apart where the caller had them so
    assert flops == apart and flops.recurrent > 0
    assert not hasattr(model, "pair_grus")  # the switch is not the model's
