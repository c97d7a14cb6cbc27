"""ONNX Runtime in parts: scenes side by side split exactly at their vehicle blocks, run on
single-thread sessions in parallel, and answer what one session answers, in target order."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from citf_core.model import load_exported
from citf_core.model.integrity import OUTPUT_FIELDS
from citf_core.model.onnx_parallel import OnnxSplit, plan_parts, vehicle_blocks
from citf_core.sampling.config import SamplerConfig
from citf_core.sampling.scene import build_scene
from citf_core.scene import SceneBatch, concat_scenes
from tests.citf_core.model.test_scene_citf import TARGETS, highway


def _scenes(n: int) -> list[SceneBatch]:
    cfg = SamplerConfig()
    return [
        build_scene(highway(v=8 + i, seed=i), np.arange(2, 8 + i), cfg).to_batch() for i in range(n)
    ]


def test_vehicle_blocks_are_where_no_neighbour_edge_crosses() -> None:
    scenes = _scenes(3)
    batch = concat_scenes(scenes)
    sizes = np.cumsum([0] + [s.vehicles for s in scenes]).tolist()
    assert vehicle_blocks(batch.neighbors) == sizes
    assert vehicle_blocks(scenes[0].neighbors) == [0, scenes[0].vehicles]
    table = batch.neighbors.clone()
    table[0, -1] = sizes[1]  # one edge from the first scene into the second joins them
    assert vehicle_blocks(table) == [0, *sizes[2:]]
    table[sizes[2], 0] = 0  # and one from the third back into the first joins all
    assert vehicle_blocks(table) == [0, sizes[-1]]
    assert vehicle_blocks(torch.full((5, 3), -1)) == [0, 1, 2, 3, 4, 5]  # nobody's neighbour


def test_parts_take_whole_blocks_balanced_by_targets() -> None:
    batch = concat_scenes(_scenes(4))  # 6, 7, 8, 9 targets
    plan = plan_parts(batch.neighbors, batch.targets, 2, 4)
    assert [len(idx) for _, idx in plan] == [13, 17]
    for rows, idx in plan:  # every target of a part lies in its vehicle rows
        t = batch.targets[idx]
        assert bool(((t >= rows.start) & (t < rows.stop)).all())
    covered = torch.cat([idx for _, idx in plan]).sort().values
    assert torch.equal(covered, torch.arange(batch.size))
    assert len(plan_parts(batch.neighbors, batch.targets, 2, 16)) == 1  # too few per part
    one = _scenes(1)[0]
    assert len(plan_parts(one.neighbors, one.targets, 2, 1)) == 1  # one connected scene


def _close(a: object, b: object) -> None:
    for name in OUTPUT_FIELDS:
        torch.testing.assert_close(getattr(a, name), getattr(b, name), rtol=1e-4, atol=1e-4)


def test_parts_answer_what_one_session_answers(onnx_dir: Path) -> None:
    one = load_exported(onnx_dir, runtime="onnx", threads=1)
    split = one.split_rows(2, min_rows=2)
    assert isinstance(split.module, OnnxSplit) and split.runtime == "onnx"
    assert split.module.singles[0] is one.module  # the loaded session is not made twice
    batch = concat_scenes(_scenes(3))
    _close(split.predict(batch), one.predict(batch))
    # targets in any order come back in that order
    shuffled = torch.randperm(batch.size, generator=torch.Generator().manual_seed(0))
    mixed = replace(
        batch,
        targets=batch.targets[shuffled],
        origin_xy_m=batch.origin_xy_m[shuffled],
        heading_rad=batch.heading_rad[shuffled],
    )
    _close(split.predict(mixed), one.predict(mixed))
    single = build_scene(highway(), TARGETS, SamplerConfig()).to_batch()
    _close(split.predict(single), one.predict(single))  # one scene: the whole session


def test_parts_refuse_bad_input_before_any_session_runs(onnx_dir: Path) -> None:
    split = load_exported(onnx_dir, runtime="onnx").split_rows(2, min_rows=2)
    bad = concat_scenes(_scenes(2))
    bad.neighbors[-1, 0] = bad.vehicles
    with pytest.raises(ValueError, match="outside"):
        split.predict(bad)


def test_a_graph_changed_after_loading_is_refused_by_the_split(
    onnx_dir: Path, tmp_path: Path
) -> None:
    import shutil

    out = Path(shutil.copytree(onnx_dir, tmp_path / "changed"))
    loaded = load_exported(out, runtime="onnx")
    (out / "model.onnx").write_bytes(b"another graph")
    with pytest.raises(ValueError, match="is not the model its manifest describes"):
        loaded.split_rows(2)
