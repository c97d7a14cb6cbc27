"""Train/serve parity on a real US-101 scene: the service, fed frame by frame, predicts
what the offline pipeline (grid recording + sample maker + the same model) predicts, for
the target-centric model (windows) and the scene-centric one (scenes), and for a model
trained on young tracks too (its targets from 1 s of history: the short-history windows)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from citf_core.features import FeatureConfig
from citf_core.model import ExportedModel
from citf_core.sampling import SamplerConfig, grid_recording, make_samples
from citf_core.sampling.frame import to_world_frame
from tests.requires import require
from tests.service.conftest import make_client

SCENE = (
    Path(__file__).resolve().parents[2]
    / "../shared/data/ngsim-us101-commonroad/USA_US101-10_1_T-1.xml"
)


def offline(
    df, model: ExportedModel, short_history_steps: int | None = None
) -> dict[tuple[int, int], np.ndarray]:
    """(vehicle, grid index) -> (M, F, 2) world-frame means of the offline pipeline (of
    the short-history windows with ``short_history_steps``)."""
    sampler = SamplerConfig()
    rec = grid_recording(
        "us101", df["t"].to_numpy(float), df["vehicle_id"].to_numpy(np.int64),
        df[["x", "y", "vx", "vy", "ax", "ay"]].to_numpy(float), df["heading"].to_numpy(float),
        np.full(len(df), np.nan), sampler.dt_s,
    )  # fmt: skip
    out = {}
    for s in make_samples(
        rec, sampler, FeatureConfig(), stride=1, short_history_steps=short_history_steps
    ):
        pred = model.predict(s.scene.to_batch() if model.scene else s.inputs.to_batch())
        mu = pred.mu_m.numpy().astype(np.float64)
        b, m, f, _ = mu.shape
        world = to_world_frame(mu.reshape(b, m * f, 2), s.inputs.origin_xy_m, s.inputs.heading_rad)
        for i, (v, t) in enumerate(zip(s.vehicle_id, s.t_s, strict=True)):
            out[(int(v), round(t / sampler.dt_s))] = world[i].reshape(m, f, 2)
    return out


@pytest.mark.parametrize("form", ["windows", "scene", "young"])
def test_replayed_scene_matches_the_offline_pipeline(
    form: str, request: pytest.FixtureRequest
) -> None:
    require(SCENE.is_file(), f"the real US-101 scene at {SCENE} (shared data)")
    from citf_core.data.sources.commonroad import CommonRoadSource

    df = CommonRoadSource().load(SCENE)
    prefix = "" if form == "windows" else "scene_"
    model: ExportedModel = request.getfixturevalue(prefix + "model")
    assert model.scene == (form != "windows")
    if form == "young":  # the same network, as if trained on 1 s short-history windows too
        model = replace(model, manifest={**model.manifest, "min_history_s": 1.0})
        assert model.min_history_steps == 6
        reference = offline(df, model) | offline(df, model, short_history_steps=6)
        with make_client(request.getfixturevalue("scene_model_dir"), model) as client:
            young = _replay(client, df, reference)
        assert young >= 300
        return
    _replay(request.getfixturevalue(prefix + "client"), df, offline(df, model))


def _replay(client: TestClient, df, reference: dict[tuple[int, int], np.ndarray]) -> int:
    """Stream ``df`` frame by frame; every answered path the reference has must match it.
    Returns how many of them were of targets seen for less than the full history."""
    on_grid = off_grid = young = 0
    first_k = df.groupby("vehicle_id")["t"].min().map(lambda t: int(np.ceil(t / 0.2 - 1e-6)))
    for t, frame in df.groupby("t", sort=True):
        body = {
            "session_id": "us101",
            "timestamp": float(t),
            "vehicles": [
                {
                    "id": int(r.vehicle_id),
                    "x": r.x,
                    "y": r.y,
                    "vx": r.vx,
                    "vy": r.vy,
                    "ax": r.ax,
                    "ay": r.ay,
                    "heading": r.heading,
                }
                for r in frame.itertuples()
            ],
        }
        answer = client.post("/v1/predict", json=body).json()
        k = int(np.floor(t / 0.2 + 1e-6))
        w = (t - k * 0.2) / 0.2
        for obj in answer["objects"]:
            ref = reference.get((obj["object_id"], k))
            if ref is None:
                continue  # the sample maker also needs one future step
            nxt = np.concatenate([ref[:, 1:], 2 * ref[:, -1:] - ref[:, -2:-1]], 1)
            expected = ref + w * (nxt - ref)
            got = np.array(
                [[[p["x"], p["y"]] for p in pp["path"]] for pp in obj["predicted_paths"]]
            )
            np.testing.assert_allclose(got, expected, atol=1e-5, rtol=0)
            on_grid, off_grid = on_grid + (w < 1e-9), off_grid + (w >= 1e-9)
            young += k - first_k[obj["object_id"]] < 15
    assert on_grid >= 300 and off_grid >= 300
    return young
