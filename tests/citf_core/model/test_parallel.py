"""Row-split inference: the same outputs as one forward, for every split of the batch."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from citf_core.model import build_model, export_model, load_exported, predict, script_model
from citf_core.model.parallel import RowSplit, row_split
from tests.citf_core.model.conftest import random_batch


@pytest.mark.parametrize("kind", ["citf", "lstm", "cv"])
@pytest.mark.parametrize(("rows", "parts"), [(1, 2), (7, 2), (8, 2), (9, 2), (13, 3), (13, 8)])
def test_split_equals_one_forward(kind: str, rows: int, parts: int) -> None:
    torch.manual_seed(0)
    model = script_model(build_model(kind).eval())
    split = row_split(model, parts, min_rows=2)
    b = random_batch(batch=rows, agents=4, seed=rows)
    inputs = (b.kinematics, b.safety, b.behaviour, b.agent_mask, b.history_mask)
    with torch.no_grad():
        whole, chunks = model(*inputs), split(*inputs)
    assert len(chunks) == len(whole) == 6
    for a, c in zip(whole, chunks, strict=True):
        assert a.shape == c.shape
        assert torch.allclose(a, c, atol=1e-6, rtol=1e-5)


def test_exported_model_split_rows(tmp_path: Path) -> None:
    torch.manual_seed(0)
    loaded = load_exported(export_model(build_model("citf").eval(), tmp_path / "m"))
    assert loaded.split_rows(1) is loaded
    split = loaded.split_rows(2, min_rows=2)
    assert split.manifest == loaded.manifest and split.path == loaded.path
    batch = random_batch(batch=6, agents=3)
    a, b = loaded.predict(batch), split.predict(batch)
    assert torch.allclose(a.mu_m, b.mu_m, atol=1e-5) and torch.equal(
        a.mode_prob.argmax(1), b.mode_prob.argmax(1)
    )
    assert predict(split.module, batch).mu_m.shape == a.mu_m.shape


def test_bad_parts_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        RowSplit(build_model("cv"), parts=0)


@pytest.mark.parametrize(("targets", "parts"), [(1, 2), (7, 2), (10, 3)])
def test_scene_split_equals_one_forward(targets: int, parts: int) -> None:
    import numpy as np

    from citf_core.model.parallel import scene_split
    from citf_core.sampling.config import SamplerConfig
    from citf_core.sampling.scene import build_scene
    from tests.citf_core.model.test_scene_citf import highway

    torch.manual_seed(0)
    model = script_model(build_model("citf-scene").eval())
    split = scene_split(model, parts, min_rows=2)
    rows = np.arange(2, 2 + targets)
    batch = build_scene(highway(), rows, SamplerConfig()).to_batch()
    with torch.no_grad():
        whole, chunks = predict(model, batch), predict(split, batch)
    # products of another width may round their last bit differently: 1e-6 relative
    torch.testing.assert_close(whole.mu_m, chunks.mu_m, atol=1e-5, rtol=1e-6)
    torch.testing.assert_close(whole.mode_prob, chunks.mode_prob, atol=1e-6, rtol=0)
