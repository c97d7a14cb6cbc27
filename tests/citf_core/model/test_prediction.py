"""The Prediction contract: shape checks and the invariants it reports."""

from __future__ import annotations

import pytest
import torch

from citf_core.batch import N_BEHAVIOUR, N_KINEMATICS, N_SAFETY
from citf_core.model import MODE_NAMES, Prediction
from citf_core.model.inputs import CHANNEL_WIDTHS


def _pred(**over: torch.Tensor) -> Prediction:
    b, m, f = 2, 9, 25
    fields = {
        "mu_m": torch.zeros(b, m, f, 2),
        "sigma_m": torch.ones(b, m, f, 2),
        "rho": torch.zeros(b, m, f),
        "mode_prob": torch.full((b, m), 1 / m),
        "lateral_prob": torch.full((b, 3), 1 / 3),
        "longitudinal_prob": torch.full((b, 3), 1 / 3),
    }
    fields.update(over)
    return Prediction(**fields)


def test_valid_prediction() -> None:
    pred = _pred()
    assert pred.validity_errors() == [] and pred.mode_names == MODE_NAMES
    assert pred.most_likely_xy_m().shape == (2, 25, 2)


def test_shape_mismatch_is_refused() -> None:
    with pytest.raises(ValueError, match="rho must have shape"):
        _pred(rho=torch.zeros(2, 9, 24))


@pytest.mark.parametrize(
    ("over", "message"),
    [
        ({"sigma_m": torch.zeros(2, 9, 25, 2)}, "sigma_m must be positive"),
        ({"rho": torch.ones(2, 9, 25)}, "|rho|"),
        ({"mode_prob": torch.ones(2, 9)}, "mode_prob must sum to 1"),
    ],
)
def test_invariant_violations_are_reported(over: dict, message: str) -> None:
    assert any(message in e for e in _pred(**over).validity_errors())


def test_scripted_width_literals_match_the_batch_contract() -> None:
    assert (N_KINEMATICS, N_SAFETY, N_BEHAVIOUR) == CHANNEL_WIDTHS == (6, 5, 18)
