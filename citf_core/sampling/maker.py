"""The training-sample maker: a grid recording -> windows of model inputs with targets.

A recording is processed in chunks of current frames; each chunk computes the spec
features of every vehicle over the frames its windows need (with enough warm-up for the
3 s feature window and the derivatives) and samples every ``stride``-th frame, so memory
stays bounded by the chunk, not the recording.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from citf_core.features import FeatureConfig, compute_table_features
from citf_core.features.window import WindowSpec
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.frame import rotation, to_target_frame
from citf_core.sampling.maneuvers import lateral_label, longitudinal_label
from citf_core.sampling.recording import GridRecording
from citf_core.sampling.scene import SceneArrays, build_scene
from citf_core.sampling.window import SampleArrays, SceneHistory, build_samples


@dataclass(frozen=True)
class SampleSet:
    """B samples: model inputs (windows, and their scene), training targets and where
    each came from.

    future_xy_m: (B, F, 2) target frame, zeros where unobserved; future_mask: (B, F).
    lateral, longitudinal: (B,) int64 maneuver indices. vehicle_id: (B,), t_s: (B,)
    current time, recording: the recording's name.
    """

    inputs: SampleArrays
    scene: SceneArrays
    future_xy_m: np.ndarray
    future_mask: np.ndarray
    lateral: np.ndarray
    longitudinal: np.ndarray
    vehicle_id: np.ndarray
    t_s: np.ndarray
    recording: str

    @property
    def size(self) -> int:
        return int(self.lateral.size)


@dataclass(frozen=True)
class _Block:
    """Dense (vehicle, frame) arrays of one chunk; frame index f = k - k0."""

    k0: int
    ids: np.ndarray  # (V,)
    present: np.ndarray  # (V, T) bool
    kinematics: np.ndarray  # (V, T, 6)
    features: np.ndarray  # (V, T, 23)
    heading: np.ndarray  # (V, T)
    lane: np.ndarray  # (V, T)


def make_samples(
    rec: GridRecording,
    sampler: SamplerConfig,
    features: FeatureConfig,
    stride: int = 5,
    chunk_frames: int = 500,
    short_history_steps: int | None = None,
) -> Iterator[SampleSet]:
    """Samples at every frame k with k % stride == 0 of every vehicle with a full history
    that ``rec.target_ids`` allows (every vehicle when it is None).

    short_history_steps: instead, the vehicles seen for at least that many steps but fewer
    than the history (young tracks, whose windows hold the long futures that a short
    recording's full-history windows lack; trained on, never scored).
    """
    if rec.size == 0:
        return
    h, f, m = sampler.history_steps, sampler.future_steps, sampler.maneuver_steps
    if short_history_steps is not None and not 2 <= short_history_steps < h:
        raise ValueError(f"short_history_steps must be in [2, {h}), got {short_history_steps}")
    warmup = (h - 1) + WindowSpec.of(features, rec.dt_s).frames + 2
    first = int(rec.k.min()) + (short_history_steps or h) - 1
    first += (-first) % stride
    last = int(rec.k.max()) - 1
    for a in range(first, last + 1, chunk_frames):
        b = min(a + chunk_frames, last + 1)
        block = _block(rec, a - max(warmup, m), b + max(f, m), features)
        allowed = np.isin(block.ids, block.ids if rec.target_ids is None else rec.target_ids)
        for k in range(a + (-a) % stride, b, stride):
            samples = _samples_at(block, k, rec, sampler, allowed, short_history_steps)
            if samples is not None:
                yield samples


def _block(rec: GridRecording, lo: int, hi: int, features: FeatureConfig) -> _Block:
    sel = (rec.k >= lo) & (rec.k < hi)
    k, veh, kin = rec.k[sel], rec.vehicle_id[sel], rec.kinematics[sel]
    feats = compute_table_features(k, veh, kin[:, :2], kin[:, 2:4], kin[:, 4:6], rec.dt_s, features)
    ids, v = np.unique(veh, return_inverse=True)
    shape = (ids.size, hi - lo)
    t = k - lo
    present = np.zeros(shape, dtype=bool)
    present[v, t] = True
    dense = [np.zeros((*shape, c)) for c in (6, feats.shape[1])]
    dense[0][v, t], dense[1][v, t] = kin, feats
    heading, lane = np.full(shape, np.nan), np.full(shape, np.nan)
    heading[v, t], lane[v, t] = rec.heading_rad[sel], rec.lane[sel]
    return _Block(lo, ids, present, dense[0], dense[1], heading, lane)


def _samples_at(
    block: _Block,
    k: int,
    rec: GridRecording,
    cfg: SamplerConfig,
    allowed: np.ndarray,
    short_history_steps: int | None,
) -> SampleSet | None:
    """Samples at frame k of the block's vehicles that may be targets (``allowed``: (V,))
    with a full history, or with a short one of at least ``short_history_steps``."""
    h, f = cfg.history_steps, cfg.future_steps
    now = k - block.k0
    hist = slice(now - h + 1, now + 1)
    rows = np.flatnonzero(block.present[:, now])
    seen = block.present[rows, hist].sum(axis=1)  # tracks have no gaps
    if short_history_steps is None:
        history_ok = seen == h
    else:
        history_ok = (seen >= short_history_steps) & (seen < h)
    full = history_ok & block.present[rows, now + 1] & allowed[rows]
    if not full.any():
        return None
    scene = SceneHistory(
        ids=block.ids[rows],
        kinematics=block.kinematics[rows, hist],
        features=block.features[rows, hist],
        mask=block.present[rows, hist],
        heading_rad=block.heading[rows, now],
    )
    targets = np.flatnonzero(full)
    partial = short_history_steps is not None
    inputs = build_samples(scene, targets, cfg, partial=partial)
    scene_inputs = build_scene(scene, targets, cfg, partial=partial)
    tv = rows[targets]
    fut = slice(now + 1, now + 1 + f)
    rot = rotation(inputs.heading_rad)
    fut_mask = block.present[tv, fut]
    fut_xy = to_target_frame(
        block.kinematics[tv, fut, :2], inputs.origin_xy_m, rot, is_position=True
    )
    lat, lon = _labels(block, tv, now, inputs, cfg)
    return SampleSet(
        inputs=inputs,
        scene=scene_inputs,
        future_xy_m=np.where(fut_mask[..., None], fut_xy, 0.0),
        future_mask=fut_mask,
        lateral=lat,
        longitudinal=lon,
        vehicle_id=block.ids[tv],
        t_s=np.full(tv.size, k * rec.dt_s),
        recording=rec.name,
    )


def _labels(
    block: _Block, vehicles: np.ndarray, now: int, inputs: SampleArrays, cfg: SamplerConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Maneuver labels from each target's own track around ``now`` (contiguous presence)."""
    m, span = cfg.maneuver_steps, max(cfg.maneuver_steps, cfg.future_steps)
    lo, hi = now - max(m, cfg.history_steps - 1), now + span + 1
    xy = block.kinematics[vehicles, lo:hi, :2]
    local = to_target_frame(xy, inputs.origin_xy_m, rotation(inputs.heading_rad), is_position=True)
    lat, lon = np.zeros(vehicles.size, np.int64), np.zeros(vehicles.size, np.int64)
    n = now - lo
    for i, v in enumerate(vehicles):
        start, stop = _run(block.present[v, lo:hi], n)
        lanes = block.lane[v, lo:hi][start:stop]
        lat[i] = lateral_label(local[i, start:stop], lanes, n - start, cfg)
        lon[i] = longitudinal_label(xy[i, start:stop], n - start, cfg)
    return lat, lon


def _run(seen: np.ndarray, n: int) -> tuple[int, int]:
    """[start, stop) of the run of True around index n (tracks have no gaps)."""
    before = np.flatnonzero(~seen[:n])
    after = np.flatnonzero(~seen[n:])
    return (int(before[-1]) + 1 if before.size else 0), (
        n + int(after[0]) if after.size else seen.size
    )
