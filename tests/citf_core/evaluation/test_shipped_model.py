"""The shipped default model holds its recorded quality on real scenes.

Every other test runs untrained models, so a broken export, a wrong model file or a change
to the features or sampler would pass them. Here models/citf-default is scored on three
real scenes (two US-101, one Lankershim) and must give the numbers recorded in
shipped_quality.json (written by ``make shipped-quality``) and beat constant velocity on
the same windows. The shipped model was trained on these scenes: this guards the artefact
and the pipeline, not generalisation (docs/results.md has the held-out numbers).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from citf_core.evaluation.data import load_eval_samples
from citf_core.evaluation.run import LoadedModel, evaluate_model, load_any_model
from citf_core.model import load_exported

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = ROOT / "models" / "citf-default"
RECORDED = Path(__file__).with_name("shipped_quality.json")
DATA = ROOT / "../shared/data"
SCENES = (
    "ngsim-us101-commonroad/USA_US101-3_1_T-1.xml",
    "ngsim-us101-commonroad/USA_US101-10_1_T-1.xml",
    "ngsim-lankershim-commonroad/USA_Lanker-2_11_T-1.xml",
)
# Tolerance against the recorded numbers: the same model and data give the same numbers up
# to float summation order across BLAS builds.
REL_TOL = 0.01


def scene_paths() -> list[Path]:
    """The real scenes; skipped where the shared data are absent, failed under CI."""
    paths = [DATA / s for s in SCENES]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        if os.environ.get("CI"):
            pytest.fail(f"CI must score the shipped model on real scenes: missing {missing}")
        pytest.skip(f"real scenes not found: {missing} (shared data absent)")
    return paths


def score(spec: str | LoadedModel, paths: list[Path]) -> dict:
    """citf evaluate's metrics of ``spec`` (or a loaded model) on ``paths``, one scene
    file at a time."""
    model = load_any_model(spec) if isinstance(spec, str) else spec
    results = {}
    for path in paths:
        samples, _ = load_eval_samples(
            path, "commonroad", "all", model.sampler, model.features, stride=1
        )
        results[path.stem] = evaluate_model(model, samples)
    return results


def quality_record(paths: list[Path]) -> dict:
    """What shipped_quality.json holds: per scene, the model's and CV's ADE, RMSE per
    horizon, and the sample count."""
    keep = ("samples", "ade_m", "rmse_m", "min_ade_m")
    model, cv = score(str(SHIPPED), paths), score("cv", paths)
    return {
        name: {"model": {k: model[name][k] for k in keep}, "cv": {k: cv[name][k] for k in keep}}
        for name in model
    }


@pytest.fixture(scope="module")
def measured() -> dict:
    if not (SHIPPED / "model.ts").is_file():
        pytest.fail(f"the shipped model is missing: {SHIPPED}")
    return quality_record(scene_paths())


def test_the_shipped_model_gives_its_recorded_numbers(measured: dict) -> None:
    recorded = json.loads(RECORDED.read_text())
    assert set(measured) == set(recorded)
    for name, rec in recorded.items():
        got = measured[name]["model"]
        assert got["samples"] == rec["model"]["samples"], name
        assert got["ade_m"] == pytest.approx(rec["model"]["ade_m"], rel=REL_TOL), name
        for h, value in rec["model"]["rmse_m"].items():
            if value is not None and math.isfinite(value):  # no point at 5 s: NaN
                assert got["rmse_m"][h] == pytest.approx(value, rel=REL_TOL), (name, h)


def test_the_runtime_the_service_takes_scores_as_the_torchscript_does(measured: dict) -> None:
    """The service runs model.onnx where the export has it (CITF_RUNTIME=auto), so the
    shipped export has it and it must give model.ts's numbers on the same windows."""
    manifest = json.loads((SHIPPED / "manifest.json").read_text())
    assert manifest.get("onnx_file") == "model.onnx", "export the shipped model with --onnx"
    exported = load_exported(SHIPPED, runtime="auto", threads=1)  # the CI's cores are shared
    assert exported.runtime == "onnx"
    loaded = LoadedModel(exported.module, SHIPPED.name, exported.sampler, exported.features)
    for name, got in score(loaded, scene_paths()).items():
        ref = measured[name]["model"]
        assert got["samples"] == ref["samples"], name
        assert got["ade_m"] == pytest.approx(ref["ade_m"], rel=1e-4), name
        for h, value in ref["rmse_m"].items():
            if value is not None and math.isfinite(value):
                assert got["rmse_m"][h] == pytest.approx(value, rel=1e-4), (name, h)


def test_the_shipped_model_beats_constant_velocity_on_these_scenes(measured: dict) -> None:
    """Pooled over the scenes (window-weighted ADE), since one scene alone can go either
    way (the city's stopped queues favour CV); its modes cover the future far better."""
    pooled = {"model": 0.0, "cv": 0.0}
    for name, m in measured.items():
        assert m["model"]["samples"] == m["cv"]["samples"]
        assert m["model"]["min_ade_m"] < 0.8 * m["cv"]["min_ade_m"], name
        for who in pooled:
            pooled[who] += m[who]["samples"] * m[who]["ade_m"]
    assert pooled["model"] < 0.97 * pooled["cv"]


if __name__ == "__main__":  # make shipped-quality: record the numbers of a new shipped model
    RECORDED.write_text(json.dumps(quality_record(scene_paths()), indent=2) + "\n")
    print(f"wrote {RECORDED}")
