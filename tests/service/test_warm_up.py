"""The warm-up batches are inputs the served model takes, in both input forms."""

from __future__ import annotations

from citf_core.model import ExportedModel
from service.app import _still_scene, _still_windows


def test_still_windows_run_through_the_model(model: ExportedModel) -> None:
    prediction = model.predict(_still_windows(3, model.sampler))
    assert prediction.mu_m.shape[0] == 3


def test_a_still_scene_runs_through_the_scene_model(scene_model: ExportedModel) -> None:
    sampler = scene_model.sampler
    prediction = scene_model.predict(_still_scene(4, sampler.history_steps, sampler))
    assert prediction.mu_m.shape[0] == 4  # every vehicle is a target
