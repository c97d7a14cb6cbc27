"""Random and hand-made track tables for the feature tests."""

from __future__ import annotations

import numpy as np

from tests.citf_core.features.reference import Row


def random_tracks(
    seed: int, n_vehicles: int = 15, n_frames: int = 25, dt_s: float = 0.2, p_missing: float = 0.1
) -> list[Row]:
    """Highway-like tracks: vehicles enter and leave mid-recording and miss some frames."""
    rng = np.random.default_rng(seed)
    rows: list[Row] = []
    for vid in range(n_vehicles):
        start = int(rng.integers(0, n_frames // 2))
        end = int(rng.integers(start + 3, n_frames + 1))
        x0, y0 = rng.uniform(0, 20 * n_vehicles), rng.uniform(0, 15)
        speed = rng.uniform(0, 30)
        for k in range(start, end):
            if rng.random() < p_missing:
                continue
            x = x0 + speed * k * dt_s + rng.normal(0, 0.5)
            rows.append(
                (
                    k,
                    vid,
                    x,
                    y0 + rng.normal(0, 0.3),
                    speed + rng.normal(),
                    rng.normal(0, 0.5),
                    rng.normal(),
                    rng.normal(0, 0.3),
                )
            )
    return rows


def as_arrays(rows: list[Row]) -> tuple[np.ndarray, ...]:
    """(frame, id, pos, vel, acc) arrays of a row list."""
    arr = np.array(rows, dtype=np.float64).reshape(-1, 8)
    return (
        arr[:, 0].astype(np.int64),
        arr[:, 1].astype(np.int64),
        arr[:, 2:4],
        arr[:, 4:6],
        arr[:, 6:8],
    )
