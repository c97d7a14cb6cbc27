"""The ``objects`` of a prediction response as dicts for orjson (built fast, JSON-ready):
each path's points are pre-rendered JSON text (:mod:`service.path_json`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from citf_core.batch import LATERAL_MANEUVERS, LONGITUDINAL_MANEUVERS
from service.inference import InferenceResult, world_paths
from service.path_json import render_paths
from service.session import SessionConfig, TargetInputs


def build_objects(
    inputs: TargetInputs,
    result: InferenceResult | None,
    restarted: set[object],
    mode_names: tuple[str, ...],
    config: SessionConfig,
    max_paths: int | None = None,
    render: Callable[[np.ndarray], list[Any]] = render_paths,
) -> list[dict[str, Any]]:
    """One PredictedObject dict per target, paths in the world frame after the snapshot:
    every mode in mode order, or the ``max_paths`` most probable, most probable first
    (only those are rendered). ``render`` turns the (P, F, 6) [t, x, y, sigma_x, sigma_y,
    rho] table into P paths: JSON text by default, the Autoware form keeps the arrays."""
    if result is None or not inputs.ids:
        return []
    a, dt = result.arrays, config.sampler.dt_s
    paths = world_paths(
        a["mu_m"], a["sigma_m"], a["rho"], inputs.origin_xy_m, inputs.heading_rad,
        inputs.offset_s, dt,
    )  # fmt: skip
    b, modes, steps = paths.rho.shape
    if max_paths is None:
        chosen = np.broadcast_to(np.arange(modes), (b, modes))
    else:  # stable: equal probabilities keep the mode order
        chosen = np.argsort(-a["mode_prob"], axis=1, kind="stable")[:, :max_paths]
    k = chosen.shape[1]
    t = np.broadcast_to((np.arange(1, steps + 1) * dt)[None, None], paths.rho.shape)
    columns = [t, paths.xy_m[..., 0], paths.xy_m[..., 1], paths.sigma_x_m, paths.sigma_y_m]
    table = np.stack([*columns, paths.rho], -1)  # (B, M, F, 6)
    # (B, k, F, 6); every mode in order is the table itself, not a gather of it
    picked = table if max_paths is None else np.take_along_axis(table, chosen[..., None, None], 1)
    rendered = render(np.ascontiguousarray(picked).reshape(b * k, steps, 6))
    mode_prob = a["mode_prob"].tolist()
    labels = [_mode_labels(name) for name in mode_names]
    objects = []
    for i, vid in enumerate(inputs.ids):
        objects.append(
            {
                "object_id": vid,
                "source": "model",
                "maneuver_probabilities": _maneuvers(a, i),
                "predicted_paths": [
                    {
                        "confidence": mode_prob[i][m],
                        "lateral": labels[m][0] or _argmax(a["lateral_prob"][i], LATERAL_MANEUVERS),
                        "longitudinal": labels[m][1]
                        or _argmax(a["longitudinal_prob"][i], LONGITUDINAL_MANEUVERS),
                        "time_step": dt,
                        "path": rendered[i * k + j],
                    }
                    for j, m in enumerate(chosen[i].tolist())
                ],
                "flags": {
                    "interpolated": bool(inputs.interpolated[i]),
                    "track_restarted": vid in restarted,
                },
            }
        )
    return objects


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
