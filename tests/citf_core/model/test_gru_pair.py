"""Two GRUs run as one: the same outputs and gradients as running them apart."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from citf_core.model.gru_pair import grus_apart, paired_gru, pairing_on

# (input width, columns of the first GRU, columns of the second): CITF's full model (L_q
# reads safety and behaviour, L_k safety and priority), Model A (L_q safety only), and
# columns out of order
LAYOUTS = [
    (9, [0, 1, 2, 3, 4, 5], [0, 1, 2, 6, 7, 8]),
    (6, [0, 1, 2], [0, 1, 2, 3, 4, 5]),
    (5, [4, 0], [1, 3, 2]),
]


def gru_weights(gru: nn.GRU) -> list[torch.Tensor]:
    return [gru.weight_ih_l0, gru.weight_hh_l0, gru.bias_ih_l0, gru.bias_hh_l0]


def _paired(x: torch.Tensor, first: nn.GRU, a: list[int], second: nn.GRU, b: list[int]):
    return paired_gru(x, gru_weights(first), a, gru_weights(second), b)


def _apart(x: torch.Tensor, first: nn.GRU, a: list[int], second: nn.GRU, b: list[int]):
    return first(x[..., a])[0], second(x[..., b])[0]


@pytest.mark.parametrize(("width", "a", "b"), LAYOUTS)
def test_paired_equals_two_grus(width: int, a: list[int], b: list[int]) -> None:
    torch.manual_seed(0)
    first, second = nn.GRU(len(a), 7, batch_first=True), nn.GRU(len(b), 7, batch_first=True)
    x = torch.randn(4, 11, width)
    for got, want in zip(
        _paired(x, first, a, second, b), _apart(x, first, a, second, b), strict=True
    ):
        assert got.shape == want.shape == (4, 11, 7)
        torch.testing.assert_close(got, want, atol=1e-6, rtol=1e-5)


def test_paired_gradients_equal_two_grus() -> None:
    torch.manual_seed(1)
    width, a, b = LAYOUTS[0]
    first, second = nn.GRU(len(a), 5, batch_first=True), nn.GRU(len(b), 5, batch_first=True)
    x = torch.randn(3, 6, width, requires_grad=True)
    grads = []
    for run in (_paired, _apart):
        q, k = run(x, first, a, second, b)
        params = [x, *first.parameters(), *second.parameters()]
        grads.append(torch.autograd.grad((q * 1.3 + k.sin()).sum(), params))
    for got, want in zip(*grads, strict=True):
        torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-4)


def test_paired_scripts() -> None:
    class Pair(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.first, self.second = nn.GRU(2, 3, batch_first=True), nn.GRU(2, 3, batch_first=True)

        def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            a, b = self.first, self.second
            first = [a.weight_ih_l0, a.weight_hh_l0, a.bias_ih_l0, a.bias_hh_l0]
            second = [b.weight_ih_l0, b.weight_hh_l0, b.bias_ih_l0, b.bias_hh_l0]
            return paired_gru(x, first, [0, 1], second, [1, 2])

    for _ in range(2):  # a second module of the same class scripts too
        pair = Pair()
        x = torch.randn(2, 4, 3)
        for got, want in zip(torch.jit.script(pair)(x), pair(x), strict=True):
            torch.testing.assert_close(got, want)


@pytest.mark.parametrize("ablation", ["F", "A"])
def test_citf_with_paired_grus_equals_the_grus_apart(
    ablation: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import citf_core.model.citf as citf_module
    from citf_core.model import CITFConfig, build_model
    from tests.citf_core.model.conftest import random_batch

    calls = []

    def counted(*args: object) -> tuple[torch.Tensor, torch.Tensor]:
        calls.append(1)
        return paired_gru(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(citf_module, "paired_gru", counted)
    torch.manual_seed(0)
    model = build_model("citf", CITFConfig.ablation(ablation).to_dict()).eval()
    b = random_batch(3, 4)
    x = (b.kinematics, b.safety, b.behaviour, b.agent_mask, b.history_mask)
    with torch.no_grad():
        paired = model(*x)
        with grus_apart():
            apart = model(*x)
    assert calls == [1]  # the CPU forward took the paired path, and only once
    for got, want in zip(paired, apart, strict=True):
        torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)


def test_grus_apart_ends_with_its_block_even_when_it_raises() -> None:
    with pytest.raises(RuntimeError), grus_apart():
        assert not pairing_on()
        raise RuntimeError
    assert pairing_on()
