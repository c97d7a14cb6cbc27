"""Running sums of the evaluation metrics over batches, and the final report dict."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor

from citf_core.evaluation.metrics import (
    HORIZONS_S,
    ade_fde,
    displacement_m,
    min_over_modes,
    mixture_nll_per_point,
)
from citf_core.model.prediction import Prediction


@dataclass
class MetricSums:
    """Sums over all targets seen so far; ``result()`` gives the JSON metrics."""

    dt_s: float = 0.2
    samples: int = 0
    sq_err: dict[int, float] = field(default_factory=lambda: dict.fromkeys(HORIZONS_S, 0.0))
    seen: dict[int, int] = field(default_factory=lambda: dict.fromkeys(HORIZONS_S, 0))
    ade: float = 0.0
    fde: float = 0.0
    min_ade: float = 0.0
    min_fde: float = 0.0
    nll: float = 0.0
    lateral_correct: int = 0
    longitudinal_correct: int = 0

    def add(
        self,
        pred: Prediction,
        future_xy_m: Tensor,
        future_mask: Tensor,
        lateral: Tensor,
        longitudinal: Tensor,
    ) -> None:
        """Accumulate one batch; targets without any observed future point are skipped."""
        keep = future_mask.any(dim=1)
        if not keep.any():
            return
        pred = Prediction(*(getattr(pred, f)[keep] for f in pred.__dataclass_fields__))
        fut, mask = future_xy_m[keep], future_mask[keep]
        err = displacement_m(pred.most_likely_xy_m(), fut)
        for h in HORIZONS_S:
            step = round(h / self.dt_s) - 1
            if step < mask.shape[1]:
                self.sq_err[h] += float(err[mask[:, step], step].pow(2).sum())
                self.seen[h] += int(mask[:, step].sum())
        ade, fde = ade_fde(err, mask)
        min_ade, min_fde = min_over_modes(pred, fut, mask)
        self.samples += int(keep.sum())
        self.ade += float(ade.sum())
        self.fde += float(fde.sum())
        self.min_ade += float(min_ade.sum())
        self.min_fde += float(min_fde.sum())
        self.nll += float(mixture_nll_per_point(pred, fut, mask).sum())
        self.lateral_correct += int((pred.lateral_prob.argmax(1) == lateral[keep]).sum())
        self.longitudinal_correct += int(
            (pred.longitudinal_prob.argmax(1) == longitudinal[keep]).sum()
        )

    def result(self) -> dict[str, Any]:
        """The metric dict of ``citf evaluate`` (NaN where nothing was observed)."""
        n = max(self.samples, 1)

        def rmse(h: int) -> float:
            return math.sqrt(self.sq_err[h] / self.seen[h]) if self.seen[h] else float("nan")

        return {
            "rmse_m": {str(h): rmse(h) for h in HORIZONS_S},
            "ade_m": self.ade / n,
            "fde_m": self.fde / n,
            "min_ade_m": self.min_ade / n,
            "min_fde_m": self.min_fde / n,
            "nll": self.nll / n,
            "maneuver_accuracy": {
                "lateral": self.lateral_correct / n,
                "longitudinal": self.longitudinal_correct / n,
            },
            "samples": self.samples,
            "points_at_horizon": {str(h): self.seen[h] for h in HORIZONS_S},
        }


@torch.no_grad()
def evaluate_batches(model: torch.nn.Module, batches: Any, dt_s: float = 0.2) -> dict[str, Any]:
    """Metrics of ``model`` (eager or scripted) over an iterable of Batch."""
    from citf_core.model.inputs import predict

    sums = MetricSums(dt_s=dt_s)
    model.eval()
    for batch in batches:
        pred = predict(model, batch)
        sums.add(pred, batch.future_xy_m, batch.future_mask, batch.lateral, batch.longitudinal)
    return sums.result()
