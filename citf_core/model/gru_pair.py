"""Two GRUs over one sequence run as a single GRU: eq. 34's L_q and L_k in one pass.

Shapes: B sequences, T steps, C_in input channels, h each GRU's hidden width.

Each GRU reads some columns of one input x (B, T, C_in). Their weights are laid side by
side: the input weights widened to all C_in columns (zeros where a GRU does not read),
the recurrent weights block-diagonal, and the rows of each gate (reset, update, new,
PyTorch's order) interleaved as [first GRU's h rows; second's h rows]. Every gate is
element-wise in its own hidden unit, so hidden unit j of the pair follows exactly the
recurrence of its own GRU: the zero blocks add exact zeros. One GRU of width 2h costs
half the per-step kernel launches of two GRUs of width h (the CPU GRU runs ~45 small
operations per step), which is what their time is made of at these sizes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import Tensor

_apart = False  # set only by grus_apart()


@contextmanager
def grus_apart() -> Iterator[None]:
    """Inside the block, eager models run paired GRUs as their two modules (the same
    numbers), for code that looks at each module: FLOP counting, tests of the pairing.
    Process-wide, and TorchScript ignores it."""
    global _apart
    before, _apart = _apart, True
    try:
        yield
    finally:
        _apart = before


def pairing_on() -> bool:
    """False inside :func:`grus_apart`."""
    return not _apart


def _per_gate(first: Tensor, second: Tensor, hidden: int) -> Tensor:
    """(3h, C) and (3h, C) gate-stacked rows -> (6h, C) with gate g's rows
    [first's; second's], the layout of one GRU of width 2h ((3h,) biases give (6h, 1))."""
    pair = torch.stack([first.reshape(3, hidden, -1), second.reshape(3, hidden, -1)], dim=1)
    return pair.reshape(6 * hidden, -1)


def _widen(weight: Tensor, columns: list[int], width: int) -> Tensor:
    """(rows, len(columns)) -> (rows, width): column i goes to ``columns[i]``, others 0."""
    index = torch.tensor(columns, dtype=torch.long, device=weight.device)
    wide = torch.zeros(weight.shape[0], width, dtype=weight.dtype, device=weight.device)
    return wide.index_copy(1, index, weight)


def paired_gru(
    x: Tensor,
    first: list[Tensor],
    first_columns: list[int],
    second: list[Tensor],
    second_columns: list[int],
) -> tuple[Tensor, Tensor]:
    """x (B, T, C_in) -> (GRU_1(x[..., first_columns]), GRU_2(x[..., second_columns])),
    each (B, T, h): two one-layer, batch-first GRUs of equal width h as one GRU, each
    given as [W_ih (3h, C), W_hh (3h, h), b_ih (3h), b_hh (3h)]. Tensors, not modules:
    TorchScript types a function's module argument by the first module it compiled with."""
    h = first[1].shape[1]
    width = x.shape[-1]
    w_ih = _per_gate(
        _widen(first[0], first_columns, width), _widen(second[0], second_columns, width), h
    )
    zero = torch.zeros(3 * h, h, dtype=x.dtype, device=x.device)
    w_hh = _per_gate(torch.cat([first[1], zero], dim=1), torch.cat([zero, second[1]], dim=1), h)
    b_ih = _per_gate(first[2], second[2], h).reshape(-1)
    b_hh = _per_gate(first[3], second[3], h).reshape(-1)
    h0 = torch.zeros(1, x.shape[0], 2 * h, dtype=x.dtype, device=x.device)
    out, _ = torch.gru(x, h0, [w_ih, w_hh, b_ih, b_hh], True, 1, 0.0, False, False, True)
    return out[..., :h], out[..., h:]
