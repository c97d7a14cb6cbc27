"""FLOPs of one forward pass, with what ``torch.utils.flop_counter`` misses counted analytically.

FlopCounterMode counts the matrix products it dispatches (Linear, matmul, bmm) but neither
``aten::lstm`` (mkldnn kernel) nor, on CPU, ``scaled_dot_product_attention`` with a mask;
``aten::gru`` is partly visible (its CPU kernel dispatches matmuls), so whatever the counter
saw inside a recurrent module is discarded and all recurrent layers are counted from their
shapes, like attention: a recurrent layer costs 2 * S * T * gates * hidden *
(input + hidden) (gates: 4 LSTM, 3 GRU), attention 2 * Tq * Tk * (d_qk + d_v) per map.
Element-wise work (activations, norms) is not counted, as is usual. GRUs that run as one
(:mod:`citf_core.model.gru_pair`) are counted run apart (``grus_apart``): the model's FLOPs,
not the zero blocks of the pairing. Linear maps the code composes into one
(``GatedNorm.after_linear``) are counted as run, one product each.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn
from torch.nn import functional
from torch.overrides import TorchFunctionMode
from torch.utils.flop_counter import FlopCounterMode

from citf_core.model.gru_pair import grus_apart


@dataclass(frozen=True)
class FlopBreakdown:
    """Floating-point operations of one forward (multiply and add counted separately)."""

    matmul: int
    attention: int
    recurrent: int

    @property
    def total(self) -> int:
        """All counted FLOPs."""
        return self.matmul + self.attention + self.recurrent


class _AttentionCounter(TorchFunctionMode):
    """Adds up the FLOPs of every scaled_dot_product_attention call made inside it."""

    def __init__(self) -> None:
        super().__init__()
        self.flops = 0

    def __torch_function__(
        self, func: Any, types: Any, args: Sequence[Any] = (), kwargs: Any = None
    ) -> Any:
        if func is functional.scaled_dot_product_attention:
            q, k, v = args[0], args[1], args[2]
            maps = q.numel() // (q.shape[-2] * q.shape[-1])
            self.flops += 2 * maps * q.shape[-2] * k.shape[-2] * (q.shape[-1] + v.shape[-1])
        return func(*args, **(kwargs or {}))


def _recurrent_hook(counter: list[int]) -> Any:
    def hook(module: nn.RNNBase, inputs: tuple[Tensor, ...], _output: Any) -> None:
        x = inputs[0]
        seqs, steps = (x.shape[0], x.shape[1]) if module.batch_first else (x.shape[1], x.shape[0])
        gates = 4 if isinstance(module, nn.LSTM) else 3
        width, hidden = int(module.input_size), int(module.hidden_size)
        for _ in range(int(module.num_layers)):
            counter[0] += 2 * seqs * steps * gates * hidden * (width + hidden)
            width = hidden

    return hook


def forward_flops(model: nn.Module, inputs: Sequence[Tensor]) -> FlopBreakdown:
    """FLOPs of ``model(*inputs)`` (an eager module; hooks do not reach a scripted one)."""
    recurrent = [0]
    rnn_names = [name for name, m in model.named_modules() if isinstance(m, nn.LSTM | nn.GRU)]
    handles = [
        m.register_forward_hook(_recurrent_hook(recurrent))
        for m in model.modules()
        if isinstance(m, nn.LSTM | nn.GRU)
    ]
    try:
        with (
            grus_apart(),
            torch.no_grad(),
            FlopCounterMode(display=False) as counter,
            _AttentionCounter() as attn,
        ):
            model(*inputs)
    finally:
        for handle in handles:
            handle.remove()
    per_module = counter.get_flop_counts()
    root = type(model).__name__
    seen_in_rnn = sum(
        sum(per_module.get(f"{root}.{name}" if name else root, {}).values()) for name in rnn_names
    )
    return FlopBreakdown(counter.get_total_flops() - seen_in_rnn, attn.flops, recurrent[0])
