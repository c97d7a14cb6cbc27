"""Eager and TorchScript outputs agree for every CITF variant and every baseline."""

from __future__ import annotations

import pytest
import torch

from citf_core.model import build_model, predict, script_model

TOL = 1e-5
MODELS = [
    ("citf", {}),
    *[("citf", {"variant": v}) for v in "ABCDE"],
    ("lstm", {}),
    ("cv", {}),
    ("ca", {}),
]


def _build(kind: str, options: dict) -> torch.nn.Module:
    from citf_core.model import CITFConfig

    if "variant" in options:
        return build_model(kind, CITFConfig.ablation(options["variant"]).to_dict())
    return build_model(kind)


@pytest.mark.parametrize(
    ("kind", "options"), MODELS, ids=[f"{k}{o.get('variant', '')}" for k, o in MODELS]
)
def test_scripted_equals_eager(kind: str, options: dict, make_batch) -> None:
    torch.manual_seed(0)
    model = _build(kind, options).eval()
    scripted = script_model(model)
    for seed, (b, n) in enumerate([(2, 3), (5, 6)]):
        batch = make_batch(batch=b, agents=n, seed=seed)
        with torch.no_grad():
            eager, ts = predict(model, batch), predict(scripted, batch)
        for name in ("mu_m", "sigma_m", "rho", "mode_prob", "lateral_prob", "longitudinal_prob"):
            diff = (getattr(eager, name) - getattr(ts, name)).abs().max()
            assert diff < TOL, (name, float(diff))


def test_scripted_model_refuses_wrong_shapes(make_batch) -> None:
    scripted = script_model(build_model("citf"))
    batch = make_batch(batch=2, agents=3)
    with pytest.raises(torch.jit.Error, match="history steps"):
        scripted(
            batch.kinematics[:, :, :10],
            batch.safety,
            batch.behaviour,
            batch.agent_mask,
            batch.history_mask,
        )
