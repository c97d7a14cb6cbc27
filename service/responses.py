"""The ``objects`` of a prediction response as plain dicts (built fast, JSON-ready)."""

from __future__ import annotations

from typing import Any

import numpy as np

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS
from service.inference import InferenceResult, world_paths
from service.session import SessionConfig, TargetInputs

# Path numbers to 1e-6 (m, s, or unitless rho): far below any prediction's sigma, and the
# shortest repr of a rounded float is ~10 digits instead of 17, so a 30-vehicle response
# shrinks from ~1 MB to ~0.6 MB (and t reads 0.6, not 0.6000000000000001).
_DECIMALS = 6


def build_objects(
    inputs: TargetInputs,
    result: InferenceResult | None,
    restarted: set[object],
    mode_names: tuple[str, ...],
    config: SessionConfig,
) -> list[dict[str, Any]]:
    """One PredictedObject dict per target, paths in the world frame after the snapshot."""
    if result is None or inputs.inputs is None:
        return []
    a, dt = result.arrays, config.sampler.dt_s
    paths = world_paths(
        a["mu_m"], a["sigma_m"], a["rho"], inputs.inputs.origin_xy_m,
        inputs.inputs.heading_rad, inputs.offset_s, dt,
    )  # fmt: skip
    steps = paths.xy_m.shape[2]
    t = np.broadcast_to((np.arange(1, steps + 1) * dt)[None, None], paths.rho.shape)
    table = np.round(
        np.stack(
            [
                t,
                paths.xy_m[..., 0],
                paths.xy_m[..., 1],
                paths.sigma_x_m,
                paths.sigma_y_m,
                paths.rho,
            ],
            -1,
        ),
        _DECIMALS,
    ).tolist()  # (B, M, F, 6) as lists: one conversion for the whole response
    mode_prob = a["mode_prob"].tolist()
    labels = [_mode_labels(name) for name in mode_names]
    objects = []
    for i, vid in enumerate(inputs.ids):
        objects.append(
            {
                "object_id": vid,
                "maneuver_probabilities": _maneuvers(a, i),
                "predicted_paths": [
                    {
                        "confidence": mode_prob[i][m],
                        "lateral": labels[m][0] or _argmax(a["lateral_prob"][i], LATERAL_MANEUVERS),
                        "longitudinal": labels[m][1]
                        or _argmax(a["longitudinal_prob"][i], LONGITUDINAL_MANEUVERS),
                        "time_step": dt,
                        "path": _points(table[i][m]),
                    }
                    for m in range(len(mode_names))
                ],
                "flags": {
                    "interpolated": bool(inputs.interpolated[i]),
                    "track_restarted": vid in restarted,
                },
            }
        )
    return objects


def _points(rows: list[list[float]]) -> list[dict[str, float]]:
    """[t, x, y, sigma_x, sigma_y, rho] rows -> path point dicts (a dict display is ~2x
    faster than dict(zip(...)), and a response holds 30 x 9 x 25 of them)."""
    return [
        {"t": t, "x": x, "y": y, "sigma_x": sx, "sigma_y": sy, "rho": rho}
        for t, x, y, sx, sy, rho in rows
    ]


def _mode_labels(name: str) -> tuple[str | None, str | None]:
    lat, _, lon = name.partition("/")
    if lat in LATERAL_MANEUVERS and lon in LONGITUDINAL_MANEUVERS:
        return lat, lon
    return None, None  # a single-mode model: label its one path with the likeliest maneuvers


def _argmax(prob: np.ndarray, names: tuple[str, ...]) -> str:
    return names[int(np.argmax(prob))]


def _maneuvers(a: dict[str, np.ndarray], i: int) -> dict[str, dict[str, float]]:
    lat, lon = a["lateral_prob"][i].tolist(), a["longitudinal_prob"][i].tolist()
    return {
        "lateral": dict(zip(LATERAL_MANEUVERS, lat, strict=True)),
        "longitudinal": dict(zip(LONGITUDINAL_MANEUVERS, lon, strict=True)),
    }
