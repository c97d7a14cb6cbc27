"""Input transform and per-channel standardisation, stored in the model as buffers.

The exported TorchScript model takes raw :class:`citf_core.batch.Batch` tensors, so the
transform and the statistics travel inside it. The statistics describe the *transformed*
channels; :func:`fit_normalization` computes them with the same transform the model runs.

Safety transform (channels ttc, tet, tit, srp, drv of ``FEATURES.md``):
    ttc -> ttc_s / ttc_max_s, in [0, 1] (ttc is clipped to ttc_max_s by the spec);
    tet, tit -> unchanged (seconds, bounded by the 3 s window);
    srp, drv -> log(max(value, 1e-3)): the paper's log(R) (eq. 6). R = exp(-q) lies in
    (0, 1], with 0 meaning "no approaching neighbour"; the floor keeps log finite and maps
    "no risk" next to "very distant risk" (q >= 6.9), which is what it means.
Behaviour transform: log1p (all 18 criteria are non-negative; BTI/BCI divide by dt and
    dt^2, so raw values span orders of magnitude).
Kinematics: no transform.
Priority inputs (S_i and P_i0 of eqs. 28-29, built from *raw* kinematics): divided by their
    root mean square over observed entries, without a shift, so that "unobserved" stays 0:
    differences of standardised kinematics would put the target's speed changes far below
    1, too faint to learn maneuvers from; RMS scaling puts them near 1. ``priority_scale``
    holds 18 values: S (6), P relative to the target (6), P absolute (6, ablation Model C).
"""

# No `from __future__ import annotations` here: TorchScript reads the buffer annotations
# of InputNormalizer at run time and cannot resolve them as strings.
import math
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

from citf_core.batch import N_BEHAVIOUR, N_KINEMATICS, N_SAFETY

_STD_FLOOR = 1e-6
N_PRIORITY_SCALE = 3 * N_KINEMATICS  # S, P relative, P absolute


def transform_safety(safety: Tensor, ttc_max_s: float, log_floor: float = 1e-3) -> Tensor:
    """(..., 5) raw safety indices -> (..., 5) transformed channels (see module doc)."""
    ttc = safety[..., 0:1] / ttc_max_s
    risk = torch.log(torch.clamp(safety[..., 3:5], min=log_floor))
    return torch.cat([ttc, safety[..., 1:3], risk], dim=-1)


def transform_behaviour(behaviour: Tensor) -> Tensor:
    """(..., 18) non-negative criteria -> log1p; clamp guards against tiny negatives."""
    return torch.log1p(torch.clamp(behaviour, min=0.0))


@dataclass(frozen=True)
class Normalization:
    """Per-channel mean and std of the transformed inputs (std > 0), and ttc_max_s."""

    kinematics_mean: tuple[float, ...] = (0.0,) * N_KINEMATICS
    kinematics_std: tuple[float, ...] = (1.0,) * N_KINEMATICS
    safety_mean: tuple[float, ...] = (0.0,) * N_SAFETY
    safety_std: tuple[float, ...] = (1.0,) * N_SAFETY
    behaviour_mean: tuple[float, ...] = (0.0,) * N_BEHAVIOUR
    behaviour_std: tuple[float, ...] = (1.0,) * N_BEHAVIOUR
    ttc_max_s: float = 10.0
    priority_scale: tuple[float, ...] = (1.0,) * 18  # N_PRIORITY_SCALE (see module doc)

    def __post_init__(self) -> None:
        sizes = {"kinematics": N_KINEMATICS, "safety": N_SAFETY, "behaviour": N_BEHAVIOUR}
        for group, size in sizes.items():
            for kind in ("mean", "std"):
                values = getattr(self, f"{group}_{kind}")
                if len(values) != size:
                    raise ValueError(f"{group}_{kind} needs {size} values, got {len(values)}")
                if not all(torch.isfinite(torch.tensor(values))):
                    raise ValueError(f"{group}_{kind} must be finite")
            if min(getattr(self, f"{group}_std")) <= 0:
                raise ValueError(f"{group}_std must be positive")
        if self.ttc_max_s <= 0:
            raise ValueError("ttc_max_s must be positive")
        scale = self.priority_scale
        if len(scale) != N_PRIORITY_SCALE:
            raise ValueError(f"priority_scale needs {N_PRIORITY_SCALE} values, got {len(scale)}")
        if not all(math.isfinite(v) and v > 0 for v in scale):
            raise ValueError("priority_scale must be positive and finite")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able record (lists of floats)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Normalization":
        """Inverse of :meth:`to_dict`."""
        values: dict[str, Any] = {
            k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()
        }
        return cls(**values)


def masked_stats(values: Tensor, valid: Tensor) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """values (..., C), valid (...) bool -> per-channel mean and std over valid entries."""
    flat = values.reshape(-1, values.shape[-1])[valid.reshape(-1)].double()
    if flat.shape[0] < 2:
        raise ValueError("need at least two observed steps to fit normalisation statistics")
    std = flat.std(dim=0).clamp(min=_STD_FLOOR)
    return tuple(flat.mean(dim=0).tolist()), tuple(std.tolist())


def masked_rms(values: Tensor, valid: Tensor) -> tuple[float, ...]:
    """values (..., C), valid (...) bool -> per-channel root mean square (floored); 1.0
    where nothing is observed (e.g. no sample has a neighbour: those inputs stay 0)."""
    flat = values.reshape(-1, values.shape[-1])[valid.reshape(-1)].double()
    if flat.shape[0] < 1:
        return (1.0,) * values.shape[-1]
    return tuple(flat.pow(2).mean(dim=0).sqrt().clamp(min=_STD_FLOOR).tolist())


def priority_scales(kinematics: Tensor, valid: Tensor) -> tuple[float, ...]:
    """RMS of S (first differences), P relative and P absolute over observed entries:
    raw kinematics (B, N, H, 6), valid (B, N, H) -> 18 floats (see module doc)."""
    step_ok = valid[:, :, 1:] & valid[:, :, :-1]
    s = masked_rms(kinematics[:, :, 1:] - kinematics[:, :, :-1], step_ok)
    pair_ok = (valid & valid[:, :1])[:, 1:]  # the target's own P is 0 by definition
    p_rel = masked_rms(kinematics[:, 1:] - kinematics[:, :1], pair_ok)
    return s + p_rel + masked_rms(kinematics, valid)


def fit_normalization(
    kinematics: Tensor, safety: Tensor, behaviour: Tensor, valid: Tensor, ttc_max_s: float
) -> "Normalization":
    """Statistics over the observed steps: inputs (B, N, H, C), valid (B, N, H) bool."""
    k_mean, k_std = masked_stats(kinematics, valid)
    s_mean, s_std = masked_stats(transform_safety(safety, ttc_max_s), valid)
    b_mean, b_std = masked_stats(transform_behaviour(behaviour), valid)
    scale = priority_scales(kinematics, valid)
    return Normalization(k_mean, k_std, s_mean, s_std, b_mean, b_std, ttc_max_s, scale)


class InputNormalizer(nn.Module):
    """Transform + standardise raw inputs; statistics are buffers so they export with it."""

    kinematics_mean: torch.Tensor
    kinematics_std: torch.Tensor
    safety_mean: torch.Tensor
    safety_std: torch.Tensor
    behaviour_mean: torch.Tensor
    behaviour_std: torch.Tensor
    priority_scale: torch.Tensor

    def __init__(self, stats: Normalization) -> None:
        super().__init__()
        self.ttc_max_s = float(stats.ttc_max_s)
        scale = stats.priority_scale
        self.register_buffer("priority_scale", torch.tensor(scale, dtype=torch.float32))
        for group in ("kinematics", "safety", "behaviour"):
            for kind in ("mean", "std"):
                name = f"{group}_{kind}"
                self.register_buffer(name, torch.tensor(getattr(stats, name), dtype=torch.float32))

    def kinematics(self, x: Tensor) -> Tensor:
        """(..., 6) raw -> (..., 6) standardised."""
        return (x - self.kinematics_mean) / self.kinematics_std

    def safety(self, x: Tensor) -> Tensor:
        """(..., 5) raw -> (..., 5) transformed and standardised."""
        return (transform_safety(x, self.ttc_max_s) - self.safety_mean) / self.safety_std

    def behaviour(self, x: Tensor) -> Tensor:
        """(..., 18) raw -> (..., 18) transformed and standardised."""
        return (transform_behaviour(x) - self.behaviour_mean) / self.behaviour_std

    def priority(self, pooled: Tensor, relative: bool) -> Tensor:
        """(..., 12) raw S ‖ P (eqs. 28-29) -> (..., 12) divided by their RMS scales."""
        scale = self.priority_scale  # 6 = N_KINEMATICS (TorchScript reads no globals)
        p_scale = scale[6:12] if relative else scale[12:]
        return pooled / torch.cat([scale[:6], p_scale])

    def own_steps(self, s: Tensor) -> Tensor:
        """(..., 6) raw first differences S_i -> divided by their RMS scales."""
        return s / self.priority_scale[:6]

    def pair(self, p: Tensor, relative: bool) -> Tensor:
        """(..., 6) raw pair kinematics P_ij (relative, or absolute for Model C) -> scaled."""
        return p / self.pair_scale(relative)

    def pair_scale(self, relative: bool) -> Tensor:
        """(6,) what ``pair`` divides P_ij by."""
        return self.priority_scale[6:12] if relative else self.priority_scale[12:]

    def stats(self) -> Normalization:
        """The statistics as the typed dataclass (for manifests and checkpoints)."""
        values = {
            f"{g}_{k}": tuple(getattr(self, f"{g}_{k}").tolist())
            for g in ("kinematics", "safety", "behaviour")
            for k in ("mean", "std")
        }
        scale = tuple(self.priority_scale.tolist())
        return Normalization(**values, ttc_max_s=self.ttc_max_s, priority_scale=scale)
