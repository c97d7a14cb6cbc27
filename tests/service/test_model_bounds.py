"""Model outputs that are not predictions (huge or not finite) answer 422, never 500."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch
from torch import Tensor, nn

from tests.service.conftest import make_client, stream_bodies

Outputs = tuple[Tensor, Tensor, Tensor, Tensor, Tensor, Tensor]


class ScaledSigma(nn.Module):
    """The wrapped model with its sigmas multiplied by ``factor``."""

    def __init__(self, model: nn.Module, factor: float) -> None:
        super().__init__()
        self.model = model
        self.factor = factor

    def forward(
        self, kin: Tensor, saf: Tensor, beh: Tensor, agents: Tensor, hist: Tensor
    ) -> Outputs:
        out = self.model(kin, saf, beh, agents, hist)
        return out[0], out[1] * self.factor, out[2], out[3], out[4], out[5]


@pytest.mark.parametrize("factor", [1e12, float("inf"), float("nan")])
def test_out_of_range_outputs_are_a_clear_4xx(model_dir, model, factor: float) -> None:
    broken = replace(model, module=torch.jit.script(ScaledSigma(model.module, factor)))
    with make_client(model_dir, broken) as client:
        answers = [client.post("/v1/predict", json=b) for b in stream_bodies("s")]
    refused = [r for r in answers if r.status_code != 200]
    assert refused, "some snapshot must have reached the model"
    assert all(r.status_code == 422 for r in refused)
    assert "outside what the model can predict" in refused[0].json()["error"]["message"]


def test_a_refused_pass_takes_the_snapshot_back(client, monkeypatch: pytest.MonkeyPatch) -> None:
    """The snapshot is committed before its forward pass; a pass refused (422) must leave
    the session as it was, so the answers after it equal a session that never had it."""
    import service.predictor

    refuse = {"now": False}
    within = service.predictor._within_bounds
    monkeypatch.setattr(
        service.predictor, "_within_bounds", lambda a: not refuse["now"] and within(a)
    )
    bodies = {sid: stream_bodies(sid, seconds=4.4) for sid in ("bad", "ctrl")}
    for body in bodies["bad"][:37]:
        refuse["now"] = body["timestamp"] == 3.6  # a tick: the pass runs
        answer = client.post("/v1/predict", json=body)
        assert answer.status_code == (422 if refuse["now"] else 200)
    refuse["now"] = False
    for body in bodies["ctrl"][:36]:
        assert client.post("/v1/predict", json=body).status_code == 200
    state = client.get("/v1/sessions/bad").json()
    assert state == {**client.get("/v1/sessions/ctrl").json(), "session_id": "bad"}
    for bad, ctrl in zip(bodies["bad"][37:], bodies["ctrl"][37:], strict=True):
        a, b = client.post("/v1/predict", json=bad).json(), client.post("/v1/predict", json=ctrl)
        assert a["objects"] == b.json()["objects"] and a["objects"]
    refuse["now"] = True  # a new session's first answer refused: no session is kept
    history = {**bodies["bad"][36], "session_id": "fresh"}
    history["vehicles"] = [
        {**v, "history": [{"t": b["timestamp"], **_motion(b, v["id"])} for b in bodies["bad"][:36]]}
        for v in history["vehicles"]
    ]
    assert client.post("/v1/predict", json=history).status_code == 422
    assert client.get("/v1/sessions/fresh").status_code == 404


def _motion(body: dict, vehicle_id: int) -> dict:
    (v,) = [v for v in body["vehicles"] if v["id"] == vehicle_id]
    return {k: v[k] for k in ("x", "y", "vx", "vy")}
