"""model.onnx: ONNX Runtime predicts what the TorchScript does, the loader refuses a graph
that is not the manifest's model, and a failed export leaves the directory as it was."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from citf_core.model import build_model, export_model, load_exported
from citf_core.model.integrity import OUTPUT_FIELDS
from citf_core.model.onnx_program import ONNX_FILE, session_options
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from citf_core.scene import concat_scenes
from tests.citf_core.model.test_scene_citf import TARGETS, highway


def _close(a: object, b: object) -> bool:
    return all(
        torch.allclose(getattr(a, n), getattr(b, n), rtol=1e-4, atol=1e-4) for n in OUTPUT_FIELDS
    )


def test_onnx_runtime_predicts_what_torchscript_does(onnx_dir: Path) -> None:
    scripted = load_exported(onnx_dir)
    graph = load_exported(onnx_dir, runtime="onnx")
    assert (scripted.runtime, graph.runtime) == ("torchscript", "onnx")
    assert scripted.version == graph.version  # one model, two runtimes
    one = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    few = build_scene(highway(v=5, seed=3), np.arange(2, 4), SamplerConfig()).to_batch()
    # vehicles and targets are dynamic: one scene, fewer, and two scenes side by side
    for batch in (one, few, concat_scenes([one, few])):
        assert _close(scripted.predict(batch), graph.predict(batch))


def test_auto_takes_onnx_where_the_export_has_it(onnx_dir: Path, tmp_path: Path) -> None:
    assert load_exported(onnx_dir, runtime="auto").runtime == "onnx"
    plain = export_model(build_model("citf-scene").eval(), tmp_path / "plain")
    assert load_exported(plain, runtime="auto").runtime == "torchscript"
    with pytest.raises(ValueError, match=r"no model\.onnx"):
        load_exported(plain, runtime="onnx")


def test_bad_input_is_refused_before_the_graph_runs(onnx_dir: Path) -> None:
    graph = load_exported(onnx_dir, runtime="onnx")
    bad = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    bad.neighbors[0, 0] = bad.vehicles
    with pytest.raises(ValueError, match="outside"):
        graph.predict(bad)


def test_a_graph_that_is_not_the_manifests_model_is_refused(onnx_dir: Path, tmp_path: Path) -> None:
    import onnx
    from onnx import numpy_helper

    from citf_core.model.integrity import ONNX_HASH_KEY, file_sha256

    out = Path(shutil.copytree(onnx_dir, tmp_path / "edited"))
    (out / ONNX_FILE).write_bytes(b"not a graph")
    with pytest.raises(ValueError, match="is not the model its manifest describes"):
        load_exported(out, runtime="onnx")
    graph = onnx.load(str(onnx_dir / ONNX_FILE))
    weights = max(graph.graph.initializer, key=lambda t: int(np.prod(t.dims)))
    weights.CopyFrom(numpy_helper.from_array(numpy_helper.to_array(weights) * 2.0, weights.name))
    onnx.save(graph, str(out / ONNX_FILE))
    manifest = json.loads((out / "manifest.json").read_text())
    manifest[ONNX_HASH_KEY] = file_sha256(out / ONNX_FILE)  # a consistent but wrong record
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="differs from that of the model its manifest records"):
        load_exported(out, runtime="onnx")


def test_windows_models_are_refused_for_onnx(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="scene-centric model"):
        export_model(build_model("citf").eval(), tmp_path / "paper", onnx=True)
    assert not (tmp_path / "paper").exists()
    windows = export_model(build_model("cv"), tmp_path / "cv")
    with pytest.raises(ValueError, match="runs scene-centric models only"):
        load_exported(windows, runtime="onnx")


def test_a_failed_export_leaves_the_directory_as_it_was(
    onnx_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import citf_core.model.onnx_program as onnx_program

    out = Path(shutil.copytree(onnx_dir, tmp_path / "kept"))
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def fails(model: torch.nn.Module, out_dir: Path, max_neighbors: int) -> Path:
        raise RuntimeError("the exporter failed")

    monkeypatch.setattr(onnx_program, "export_onnx", fails)
    torch.manual_seed(1)
    with pytest.raises(RuntimeError, match="the exporter failed"):
        export_model(build_model("citf-scene").eval(), out, onnx=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert load_exported(out, runtime="onnx").version == load_exported(onnx_dir).version


def test_an_export_without_onnx_drops_an_earlier_graph(onnx_dir: Path, tmp_path: Path) -> None:
    out = Path(shutil.copytree(onnx_dir, tmp_path / "again"))
    export_model(build_model("citf-scene").eval(), out)
    assert not (out / ONNX_FILE).exists()
    assert "onnx_file" not in json.loads((out / "manifest.json").read_text())


def test_every_form_takes_the_samplers_neighbour_count(tmp_path: Path) -> None:
    sampler = SamplerConfig(max_neighbors=12, neighbor_ahead_scale=3.0)
    torch.manual_seed(0)
    out = export_model(
        build_model("citf-scene").eval(),
        tmp_path / "k12",
        training_summary={"sampler": sampler.to_dict()},
        program=True,
        onnx=True,
    )
    batch = build_scene(highway(v=16, seed=2), np.arange(3, 9), sampler).to_batch()
    assert batch.neighbors.shape[1] == 12
    forms = [load_exported(out, runtime=r) for r in ("torchscript", "export", "onnx")]
    assert all(_close(forms[0].predict(batch), f.predict(batch)) for f in forms[1:])


def test_the_threads_spin_unless_told_not_to() -> None:
    key = "session.intra_op.allow_spinning"
    assert session_options(2).get_session_config_entry(key) == "1"  # the service's setting
    assert session_options(2, spin=False).get_session_config_entry(key) == "0"
