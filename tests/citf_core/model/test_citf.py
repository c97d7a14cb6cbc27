"""CITF: parameter count, ablation variants, output invariants, gradients, training step."""

from __future__ import annotations

import pytest
import torch

from citf_core.batch import INPUT_FIELDS
from citf_core.model import CITF, CITFConfig, count_parameters, parameter_table, predict
from citf_core.model.losses import mixture_nll

VARIANTS = ["A", "B", "C", "D", "E", "F"]


def test_default_size_matches_paper() -> None:
    n = count_parameters(CITF(CITFConfig()))
    assert abs(n - 294_610) / 294_610 < 0.02, n
    assert parameter_table(CITF(CITFConfig())).splitlines()[-1].endswith(f"{n:,}")


@pytest.mark.parametrize("variant", VARIANTS)
def test_variant_outputs_are_valid(variant: str, make_batch) -> None:
    config = CITFConfig.ablation(variant)
    pred = predict(CITF(config), make_batch(batch=3, agents=4))
    assert pred.mu_m.shape == (3, config.n_modes, 25, 2)
    assert pred.validity_errors() == []
    assert torch.isfinite(pred.mu_m).all()


def test_ablation_switches_remove_modules() -> None:
    a, b, d, e = (CITF(CITFConfig.ablation(v)) for v in "ABDE")
    assert a.behaviour is None and a.safety is not None
    assert b.safety is None and b.behaviour is None
    assert d.leanformer is None and d.pool is not None
    assert e.decoder.n_modes == 1
    assert not CITFConfig.ablation("C").relative_priority


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_parameter_gets_a_gradient_and_a_step_trains(variant: str, make_batch) -> None:
    torch.manual_seed(0)
    model = CITF(CITFConfig.ablation(variant))
    batch = make_batch(batch=4, agents=4, seed=1)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    loss = mixture_nll(predict(model, batch), batch.future_xy_m, batch.future_mask)
    loss.backward()
    missing = [
        n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0
    ]
    assert missing == []
    before = [p.detach().clone() for p in model.parameters()]
    optimizer.step()
    assert all(not torch.equal(b, p) for b, p in zip(before, model.parameters(), strict=True))
    new_loss = mixture_nll(predict(model, batch), batch.future_xy_m, batch.future_mask)
    assert torch.isfinite(new_loss) and new_loss < loss


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"use_safety": False}, "use_behaviour requires use_safety"),
        ({"encoder_dim": 33}, "divisible by encoder_heads"),
        ({"lean_rank": 17}, "lean_rank"),
        ({"decoder_dim": 0}, "positive"),
    ],
)
def test_bad_config_is_refused(overrides: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        CITFConfig(**overrides)


def test_unknown_ablation_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown ablation"):
        CITFConfig.ablation("G")


def test_wrong_history_length_is_refused(make_batch) -> None:
    with pytest.raises(ValueError, match="16 history steps"):
        predict(CITF(CITFConfig()), make_batch(history=12))


def test_empty_batch_is_refused_clearly(make_batch) -> None:
    batch = make_batch(batch=2)
    empty = type(batch)(*(getattr(batch, n)[:0] for n in INPUT_FIELDS))
    with pytest.raises(ValueError, match="no targets"):
        predict(CITF(CITFConfig()), empty)


def test_target_without_neighbours(make_batch) -> None:
    pred = predict(CITF(CITFConfig()), make_batch(batch=2, agents=1))
    assert pred.validity_errors() == []


def test_priority_inputs_carry_each_agents_own_history(make_batch) -> None:
    """h_bar_i of eq. 30: the target's own (p, v, a) reach the priority LSTM; without it
    the target's P_i0 is 0 and its speed is visible only as step differences."""
    batch = make_batch(batch=2, agents=3)
    valid = batch.agent_mask[:, :, None] & batch.history_mask
    kin = batch.kinematics  # identity statistics: standardised = raw
    with_history = CITF(CITFConfig())._priority_inputs(kin, kin, valid)
    without = CITF(CITFConfig(agent_history=False))._priority_inputs(kin, kin, valid)
    assert with_history.shape[-1] == 18 and without.shape[-1] == 12
    torch.testing.assert_close(with_history[..., 6:], without)
    target_now = with_history[:, 0, -1, :6]
    torch.testing.assert_close(target_now, batch.kinematics[:, 0, -1])  # identity statistics
    assert (with_history[~valid] == 0).all()
