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
