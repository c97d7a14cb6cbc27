"""The batch feature path: a whole track table (all frames of a recording) at once.

The per-frame part (:func:`frame_values`) runs once per frame; the window sums and time
derivatives are then vectorised over the whole table. Both use the same functions as the
incremental path (:mod:`citf_core.features.window`), and the window sums are exact
integers, so the two paths return bit-identical numbers on the same frames.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from citf_core.features.config import FeatureConfig
from citf_core.features.scene import FrameValues, check_kinematics, frame_values
from citf_core.features.window import (
    WindowSpec,
    assemble,
    behaviour_criteria,
    instant_terms,
    window_values,
)

ProgressFn = Callable[[int], object]


def compute_table_features(
    frame: np.ndarray,
    vehicle_id: np.ndarray,
    pos_m: np.ndarray,
    vel_mps: np.ndarray,
    acc_mps2: np.ndarray,
    dt_s: float,
    config: FeatureConfig | None = None,
    progress: ProgressFn | None = None,
) -> np.ndarray:
    """The (R, 23) features (FEATURE_NAMES order) of R track-table rows, in row order.

    frame: (R,) int frame index on a grid of step dt_s. vehicle_id: (R,) ids, unique per
    frame. pos_m, vel_mps, acc_mps2: (R, 2) world frame. progress, if given, is called with
    the number of frames just processed. Raises ValueError on duplicate (frame, vehicle),
    non-finite values or coincident vehicles (naming the ids and the frame).
    """
    config = config or FeatureConfig()
    spec = WindowSpec.of(config, dt_s)
    frame = np.asarray(frame, dtype=np.int64)
    pos_m, vel_mps, acc_mps2 = (np.asarray(a, dtype=np.float64) for a in (pos_m, vel_mps, acc_mps2))
    check_kinematics(pos_m, vel_mps, acc_mps2)
    veh = np.unique(np.asarray(vehicle_id), return_inverse=True)[1].reshape(-1)
    by_vehicle = np.lexsort((frame, veh))
    _check_unique(frame, veh, by_vehicle, np.asarray(vehicle_id))
    values = _all_frame_values(
        frame, np.asarray(vehicle_id), pos_m, vel_mps, acc_mps2, config, progress
    )
    terms = instant_terms(values.ttc_s, values.n_neighbors, config, spec)
    raw = np.stack([terms.critical, terms.tit_fixed, terms.degree], axis=1)
    sums = _window_sums(frame, veh, by_vehicle, raw, spec.frames)
    tet, tit, cum_degree = window_values(sums[:, 0], sums[:, 1], sums[:, 2], spec)
    behaviour = _behaviour(frame, veh, by_vehicle, values.centralities(cum_degree), dt_s)
    return assemble(values.ttc_s, tet, tit, values.srp, values.drv, behaviour)


def _check_unique(frame: np.ndarray, veh: np.ndarray, order: np.ndarray, ids: np.ndarray) -> None:
    f, v = frame[order], veh[order]
    dup = np.flatnonzero((f[1:] == f[:-1]) & (v[1:] == v[:-1]))
    if dup.size:
        row = order[dup[0] + 1]
        raise ValueError(f"vehicle id {ids[row]} appears twice in frame {frame[row]} (row {row})")


def _all_frame_values(
    frame: np.ndarray,
    ids: np.ndarray,
    pos_m: np.ndarray,
    vel_mps: np.ndarray,
    acc_mps2: np.ndarray,
    config: FeatureConfig,
    progress: ProgressFn | None,
) -> FrameValues:
    """frame_values of every frame, scattered back to (R,) arrays in row order."""
    n = frame.shape[0]
    out = {name: np.zeros(n) for name in FrameValues.__dataclass_fields__}
    out["n_neighbors"] = np.zeros(n, dtype=np.int64)
    order = np.argsort(frame, kind="stable")
    bounds = np.flatnonzero(np.diff(frame[order])) + 1
    for rows in np.split(order, bounds) if n else []:
        fv = frame_values(
            ids[rows], pos_m[rows], vel_mps[rows], acc_mps2[rows], int(frame[rows[0]]), config
        )
        for name in out:
            out[name][rows] = getattr(fv, name)
        if progress is not None:
            progress(1)
    return FrameValues(**out)


def _window_sums(
    frame: np.ndarray, veh: np.ndarray, order: np.ndarray, raw: np.ndarray, w: int
) -> np.ndarray:
    """(R, 3) int64 sums of raw (R, 3) over each row's vehicle's frames k-W .. k.

    Cumulative sums run in uint64 and may wrap on long tables; a window's true sum fits in
    62 bits, so the modular difference of two prefix sums is still exact.
    """
    f, v = frame[order], veh[order]
    span = np.int64(f.max() - f.min() + w + 2) if f.size else np.int64(1)
    key = v.astype(np.int64) * span + (f - (f.min() if f.size else 0))
    start = np.searchsorted(key, key - w, side="left")
    prefix = np.zeros((f.size + 1, 3), dtype=np.uint64)
    np.cumsum(raw[order].astype(np.uint64), axis=0, out=prefix[1:])
    sums = np.empty_like(raw)
    sums[order] = (prefix[1:] - prefix[start]).astype(np.int64)
    return sums


def _behaviour(
    frame: np.ndarray, veh: np.ndarray, order: np.ndarray, cent: np.ndarray, dt_s: float
) -> np.ndarray:
    """(R, 18) behaviour criteria from (R, 6) centralities, presence from the table."""
    f, v, c = frame[order], veh[order], cent[order]
    has1 = np.zeros(f.size, dtype=bool)
    has1[1:] = (v[1:] == v[:-1]) & (f[1:] == f[:-1] + 1)
    has2 = np.zeros(f.size, dtype=bool)
    has2[2:] = has1[2:] & has1[1:-1]
    c1 = np.zeros_like(c)
    c1[1:] = c[:-1]
    c2 = np.zeros_like(c)
    c2[2:] = c[:-2]
    out = np.empty((frame.size, 18))
    out[order] = behaviour_criteria(c, c1, c2, has1, has2, dt_s)
    return out
