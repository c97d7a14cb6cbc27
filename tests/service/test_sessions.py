"""Concurrent sessions stay apart; GET/DELETE; metrics parse and count what was sent."""

from __future__ import annotations

import asyncio

import httpx
import numpy as np
from prometheus_client.parser import text_string_to_metric_families

from service.app import create_app
from service.settings import ServiceSettings
from tests.service.conftest import stream_bodies


def shifted(bodies: list[dict], session_id: str, dy_m: float) -> list[dict]:
    out = []
    for b in bodies:
        vs = [{**v, "y": v["y"] + dy_m} for v in b["vehicles"]]
        out.append({**b, "session_id": session_id, "vehicles": vs})
    return out


def paths(answer: dict) -> np.ndarray:
    return np.array(
        [[[[p[k] for k in ("x", "y", "sigma_x", "sigma_y", "rho")] for p in pp["path"]]
          for pp in o["predicted_paths"]] for o in answer["objects"]]
    )  # fmt: skip


def test_concurrent_sessions_do_not_mix_and_metrics_count(model_dir, model) -> None:
    app = create_app(ServiceSettings(model_path=model_dir, warmup=False, max_wait_ms=5), model)
    base = stream_bodies(None)
    streams = {sid: shifted(base, sid, dy) for sid, dy in (("a", 0.0), ("b", 50.0), ("c", -80.0))}

    async def run_stream(c: httpx.AsyncClient, bodies: list[dict]) -> dict:
        for b in bodies:
            r = await c.post("/v1/predict", json=b)
            assert r.status_code == 200
        return r.json()

    async def main() -> tuple[dict, dict, dict, str]:
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
                together = await asyncio.gather(*(run_stream(c, s) for s in streams.values()))
                alone = await run_stream(c, shifted(base, "alone", 50.0))
                info = (await c.get("/v1/sessions/b")).json()
                assert (await c.delete("/v1/sessions/c")).status_code == 204
                assert (await c.get("/v1/sessions/c")).status_code == 404
                text = (await c.get("/metrics")).text
                return dict(zip(streams, together, strict=True)), alone, info, text

    together, alone, info, text = asyncio.run(main())
    first_y = {
        sid: a["objects"][0]["predicted_paths"][0]["path"][0]["y"] for sid, a in together.items()
    }
    assert first_y["b"] - first_y["a"] > 40 and first_y["a"] - first_y["c"] > 70
    # batched with other sessions = served alone (up to float32 batch-composition noise)
    np.testing.assert_allclose(paths(together["b"]), paths(alone), atol=1e-5)
    assert info["vehicles"] == 5 and info["last_timestamp"] == 3.4

    families = {f.name: f for f in text_string_to_metric_families(text)}
    n_posts = 4 * len(base)
    req = {s.labels["route"]: s.value for s in families["citf_requests"].samples
           if s.name == "citf_requests_total"}  # fmt: skip
    assert req["/v1/predict"] == n_posts
    hist = {(s.labels.get("route"), s.labels.get("status")): s.value
            for s in families["citf_request_duration_seconds"].samples
            if s.name.endswith("_count")}  # fmt: skip
    assert hist[("/v1/predict", "200")] == n_posts
    ready = sum(len(a["objects"]) for a in [*together.values(), alone])
    predicted = next(
        s.value for s in families["citf_predictions"].samples if s.name.endswith("_total")
    )
    assert predicted >= ready and predicted == 4 * 5 * (1 + 2 + 2)  # t = 3.0 .. 3.4: ticks 15, 16
    assert next(s.value for s in families["citf_active_sessions"].samples) == 3
    assert next(s.value for s in families["citf_tracked_vehicles"].samples) == 15
    assert "citf_feature_update_seconds" in families and "citf_batch_size" in families
    assert "citf_queue_depth" in families and "citf_inference_seconds" in families
    info_sample = families["citf_model_info"].samples[0]
    assert info_sample.labels["name"] == "citf-untrained" and info_sample.labels["kind"] == "citf"
