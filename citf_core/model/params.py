"""Parameter counting (the paper reports 294.61K parameters for CITF)."""

from __future__ import annotations

from torch import nn


def count_parameters(model: nn.Module) -> int:
    """Number of trainable scalars."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def parameter_table(model: nn.Module) -> str:
    """One line per top-level submodule with its parameter count, then the total."""
    lines = []
    for name, child in model.named_children():
        n = count_parameters(child)
        if n:
            lines.append(f"{name:<18}{n:>10,}")
    lines.append(f"{'total':<18}{count_parameters(model):>10,}")
    return "\n".join(lines)
