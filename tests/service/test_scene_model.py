"""The service with a scene-centric model: one scene per tick, scenes of several sessions
in one forward pass, and refused requests that leave the session as it was."""

from __future__ import annotations

import asyncio

import numpy as np
from fastapi.testclient import TestClient

from citf_core.model import ExportedModel
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from service.inference import InferenceWorker
from tests.citf_core.model.test_scene_citf import highway
from tests.service.conftest import stream_bodies


def test_a_stream_is_predicted_from_its_scene(scene_client: TestClient) -> None:
    bodies = [{**b, "kinematic_fallback": False} for b in stream_bodies("s")]
    answers = [scene_client.post("/v1/predict", json=b).json() for b in bodies]
    assert answers[0]["objects"] == [] and answers[0]["pending"] == [0, 1, 2, 3, 4]
    last = answers[-1]
    assert [o["object_id"] for o in last["objects"]] == [0, 1, 2, 3, 4]
    assert all(len(o["predicted_paths"]) == 9 for o in last["objects"])
    info = scene_client.get("/v1/model").json()
    assert info["manifest"]["input_form"] == "scene"


def test_a_refused_snapshot_keeps_the_session(scene_client: TestClient) -> None:
    bodies = stream_bodies("keep")
    for b in bodies[:-1]:
        assert scene_client.post("/v1/predict", json=b).status_code == 200
    before = scene_client.get("/v1/sessions/keep").json()
    twice = {**bodies[-1], "vehicles": bodies[-1]["vehicles"] + bodies[-1]["vehicles"][:1]}
    assert scene_client.post("/v1/predict", json=twice).status_code == 422
    assert scene_client.post("/v1/predict", json={**bodies[-1], "max_paths": 99}).status_code == 422
    assert scene_client.get("/v1/sessions/keep").json() == before
    after = scene_client.post("/v1/predict", json=bodies[-1]).json()
    assert len(after["objects"]) == 5


def test_scenes_of_several_sessions_share_a_forward_and_get_their_own_rows(
    scene_model: ExportedModel,
) -> None:
    scenes = [
        build_scene(highway(v=v, seed=v), np.arange(2, v), SamplerConfig()).to_batch()
        for v in (12, 5, 9)
    ]
    alone = [scene_model.predict(s).mu_m.numpy() for s in scenes]
    sizes: list[int] = []
    worker = InferenceWorker(
        scene_model,
        max_batch=64,
        max_wait_s=0.05,
        queue_size=8,
        torch_threads=1,
        observe=lambda b, _s: sizes.append(b),
    )
    worker.start()

    async def run() -> list[np.ndarray]:
        results = await asyncio.gather(*(worker.submit(s) for s in scenes))
        return [r.arrays["mu_m"] for r in results]

    try:
        together = asyncio.run(run())
    finally:
        worker.stop()
    assert sizes == [sum(s.size for s in scenes)]  # one forward for the three scenes
    for a, b in zip(alone, together, strict=True):
        # products of another width may round their last bit differently: 1e-6 relative
        np.testing.assert_allclose(a, b, atol=1e-5, rtol=1e-6)
