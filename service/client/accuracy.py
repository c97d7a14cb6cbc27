"""Online accuracy: the returned most-likely path against the recording's own future."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from service.client.recording import Recording


@dataclass
class Accuracy:
    """Sums of ADE and FDE (m) over the scored predictions, and their count."""

    ade_sum_m: float = 0.0
    fde_sum_m: float = 0.0
    count: int = 0

    def add(self, other: Accuracy) -> None:
        self.ade_sum_m += other.ade_sum_m
        self.fde_sum_m += other.fde_sum_m
        self.count += other.count

    @property
    def ade_m(self) -> float | None:
        return self.ade_sum_m / self.count if self.count else None

    @property
    def fde_m(self) -> float | None:
        return self.fde_sum_m / self.count if self.count else None


def displacement_errors(path_xy: np.ndarray, truth_xy: np.ndarray) -> tuple[float, float]:
    """(ADE, FDE) in m of a path (P, 2) against the true positions (P, 2)."""
    if path_xy.shape != truth_xy.shape or path_xy.ndim != 2 or path_xy.shape[1] != 2:
        raise ValueError(f"shapes {path_xy.shape} and {truth_xy.shape} are not both (P, 2)")
    d = np.linalg.norm(path_xy - truth_xy, axis=1)
    return float(d.mean()), float(d[-1])


def score_response(recording: Recording, stamp_s: float, body: dict[str, Any]) -> Accuracy:
    """ADE/FDE of each object's most confident path where the recording covers its horizon."""
    acc = Accuracy()
    for obj in body.get("objects", []):
        paths = obj.get("predicted_paths") or []
        if not paths or not isinstance(obj.get("object_id"), int):
            continue
        best = max(paths, key=lambda p: p["confidence"])
        points = best["path"]
        times = stamp_s + np.array([p["t"] for p in points])
        truth = recording.future_xy(obj["object_id"], times)
        if truth is None:  # the future is not in the recording: not counted
            continue
        ade, fde = displacement_errors(np.array([[p["x"], p["y"]] for p in points]), truth)
        acc.ade_sum_m, acc.fde_sum_m, acc.count = (
            acc.ade_sum_m + ade,
            acc.fde_sum_m + fde,
            acc.count + 1,
        )
    return acc
