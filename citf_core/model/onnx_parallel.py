"""ONNX Runtime on a batch of several scenes: single-thread sessions on parts, in parallel.

An intra-op thread pool pays a barrier per operator, and a forward makes hundreds of
small ones. Single-thread sessions on parts of the batch, in parallel Python threads
(ONNX Runtime releases the GIL while it runs), pay none. Vehicles interact only through
the neighbour table, so a batch of scenes side by side (the service's micro-batch of
sessions, :func:`citf_core.scene.concat_scenes`) splits exactly at the boundaries of
vehicle blocks that no neighbour edge crosses, and each part encodes only its own
vehicles. One connected scene runs whole on a session with an intra-op thread per part:
split by targets, each part would encode every vehicle, and it was not faster there
(docs/performance.md).

Shapes: V vehicles, K neighbours, B targets.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch
from torch import Tensor, nn

from citf_core.model.inputs import check_scene_inputs
from citf_core.model.onnx_program import OnnxModel
from citf_core.model.prediction import PredictionTensors
from citf_core.runtime import flush_subnormals

# (vehicle rows lo:hi, positions in the batch's targets) of one part
Part = tuple[slice, Tensor]


def vehicle_blocks(neighbors: Tensor) -> list[int]:
    """Starts of the contiguous vehicle blocks that no neighbour edge crosses, then V:
    ``neighbors`` (V, K) int64, -1 padded. Block b is rows ``starts[b]:starts[b + 1]``."""
    table = neighbors.numpy()
    v = table.shape[0]
    if v == 0:
        return [0]
    rows = np.arange(v)
    valid = table >= 0
    reach_hi = np.maximum(rows, np.where(valid, table, -1).max(axis=1, initial=-1))
    reach_lo = np.minimum(rows, np.where(valid, table, v).min(axis=1, initial=v))
    # a cut before row c is clean when no row below c reaches c or beyond, and no row
    # from c on reaches below c
    below = np.maximum.accumulate(reach_hi)[:-1]
    above = np.minimum.accumulate(reach_lo[::-1])[::-1][1:]
    cuts = np.nonzero((below < rows[1:]) & (above >= rows[1:]))[0] + 1
    return [0, *cuts.tolist(), v]


def plan_parts(neighbors: Tensor, targets: Tensor, parts: int, min_rows: int) -> list[Part]:
    """At most ``parts`` parts of whole vehicle blocks, grouped by their targets' count,
    where the batch has several blocks and ``min_rows`` targets for each of at least two
    parts; else one part, the whole batch."""
    b, v = int(targets.shape[0]), int(neighbors.shape[0])
    parts = min(parts, b // min_rows)
    if parts > 1:
        starts = vehicle_blocks(neighbors)
        if len(starts) > 2:
            return _group_blocks(starts, targets, parts)
    return [(slice(0, v), torch.arange(b))]


def _group_blocks(starts: list[int], targets: Tensor, parts: int) -> list[Part]:
    """Contiguous runs of blocks, cut at the block boundaries whose cumulative target
    counts lie nearest to multiples of B / parts; runs without targets are dropped."""
    bounds = np.asarray(starts)
    block_of = np.searchsorted(bounds, targets.numpy(), side="right") - 1
    cum = np.cumsum(np.bincount(block_of, minlength=len(bounds) - 1))
    ideal = cum[-1] * np.arange(1, parts) / parts
    last = np.abs(cum[None, :-1] - ideal[:, None]).argmin(axis=1)  # a run's last block
    ends = [*sorted(set(last.tolist())), len(cum) - 1]
    out, first = [], 0
    for end in ends:
        rows = np.nonzero((block_of >= first) & (block_of <= end))[0]
        if len(rows):
            out.append((slice(int(bounds[first]), int(bounds[end + 1])), torch.from_numpy(rows)))
        first = end + 1
    return out


class OnnxSplit(nn.Module):
    """The forward of :class:`OnnxModel`: :func:`plan_parts`'s parts on one single-thread
    session each, in parallel, outputs in the batch's target order; a batch of one part
    on ``whole`` (a session of several intra-op threads)."""

    def __init__(self, whole: OnnxModel, singles: list[OnnxModel], min_rows: int = 4) -> None:
        super().__init__()
        if not singles or min_rows < 1:
            raise ValueError("OnnxSplit needs at least one session and min_rows >= 1")
        self.whole = whole
        self.singles = singles
        self.min_rows = min_rows
        self.input_form = "scene"
        self.history_steps = whole.history_steps
        # subnormals flushed in the part threads as in the caller's (the inference thread)
        self._pool = ThreadPoolExecutor(
            max(1, len(singles) - 1), "citf-onnx", initializer=flush_subnormals
        )

    def forward(self, *inputs: Tensor) -> PredictionTensors:
        if len(inputs) != 7:
            raise ValueError(f"model takes 7 tensors, got {len(inputs)}")
        kin, saf, beh, mask, heading, neighbors, targets = inputs
        check_scene_inputs(kin, saf, beh, mask, heading, neighbors, targets, self.history_steps)
        plan = plan_parts(neighbors, targets, len(self.singles), self.min_rows)
        if len(plan) == 1:
            return self.whole.run_unchecked(inputs)
        feeds = [_part_inputs(inputs, rows, idx) for rows, idx in plan]
        futures = [
            self._pool.submit(s.run_unchecked, f)
            for s, f in zip(self.singles[1:], feeds[1:], strict=False)
        ]
        outs = [self.singles[0].run_unchecked(feeds[0])] + [f.result() for f in futures]
        return _scatter(outs, [idx for _, idx in plan], int(targets.shape[0]))


def _part_inputs(inputs: tuple[Tensor, ...], rows: slice, idx: Tensor) -> tuple[Tensor, ...]:
    """The seven inputs of vehicles ``rows`` and the targets at ``idx``, renumbered."""
    kin, saf, beh, mask, heading, neighbors, targets = inputs
    lo = rows.start
    table = neighbors[rows]
    if lo:
        table = torch.where(table >= 0, table - lo, table)
    return (kin[rows], saf[rows], beh[rows], mask[rows], heading[rows], table, targets[idx] - lo)


def _scatter(outs: list[PredictionTensors], idx: list[Tensor], b: int) -> PredictionTensors:
    """Each output of the parts written back at its targets' positions of B."""
    fields = []
    for values in zip(*outs, strict=True):
        full = values[0].new_empty((b, *values[0].shape[1:]))
        for part, rows in zip(values, idx, strict=True):
            full[rows] = part
        fields.append(full)
    return PredictionTensors(*fields)
