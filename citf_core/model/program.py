"""``torch.export`` of a model beside its TorchScript: ``model.pt2`` and its loader.

TorchScript is deprecated in the torch versions this project pins; ``torch.export`` is
its successor. The exported program holds the model's graph with dynamic batch sizes
(targets B, and vehicles V for a scene). Data-dependent input checks cannot be part of
such a graph, so the scene-centric model exports its ``predict_checked`` and
:class:`ProgramModel` runs :func:`check_scene_inputs` in Python first. The service does not
load it (docs/performance.md); ``bench/scene.py --program`` times it beside the others.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from citf_core.model.inputs import check_inputs, check_scene_inputs, wants_scene
from citf_core.model.prediction import PredictionTensors

PROGRAM_FILE = "model.pt2"
_MAX_ROWS = 1 << 16
# torch.export warns that the LSTMs' flat weight lists are assigned while tracing; they
# are rebuilt from the registered parameters, so the program holds the trained weights
_FLAT_WEIGHTS = r"The tensor attributes .*_flat_weights"


class Traced(nn.Module):
    """What is exported (here and as ONNX): the unchecked forward, outputs as a plain tuple."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model
        self.scene = wants_scene(model)

    def forward(self, *inputs: Tensor) -> tuple[Tensor, ...]:
        run: Callable[..., tuple[Tensor, ...]] = (
            self.model.predict_checked if self.scene else self.model  # type: ignore[assignment]
        )
        return tuple(run(*inputs))


Example = tuple[tuple[Tensor, ...], tuple[dict[int, Any], ...]]


def example_inputs(model: nn.Module, h: int, k: int) -> Example:
    """Example inputs of the model's form (h history steps, K = k neighbours: both fixed
    in the exported graph) and their dynamic dimensions."""
    inputs: tuple[Tensor, ...]
    if wants_scene(model):
        v, b = 6, 3
        rows = torch.arange(v)
        neighbors = torch.stack([(rows + j) % v for j in range(1, k + 1)], dim=1)
        neighbors[:, v - 1 :] = -1
        kin = torch.zeros(v, h, 6)
        kin[:, :, 0] = 10.0 * rows[:, None]
        inputs = (
            kin,
            torch.zeros(v, h, 5),
            torch.zeros(v, h, 18),
            torch.ones(v, h, dtype=torch.bool),
            torch.zeros(v),
            neighbors,
            rows[:b].clone(),
        )
        vehicles = torch.export.Dim("V", min=2, max=_MAX_ROWS)
        targets = torch.export.Dim("B", min=1, max=_MAX_ROWS)
        return inputs, (*({0: vehicles},) * 6, {0: targets})
    b, n = 3, k + 1
    agent_mask = torch.ones(b, n, dtype=torch.bool)
    inputs = (
        torch.zeros(b, n, h, 6),
        torch.zeros(b, n, h, 5),
        torch.zeros(b, n, h, 18),
        agent_mask,
        torch.ones(b, n, h, dtype=torch.bool),
    )
    batch = torch.export.Dim("B", min=1, max=_MAX_ROWS)
    return inputs, ({0: batch},) * 5


def export_program(model: nn.Module, out_dir: Path, max_neighbors: int) -> Path:
    """Write ``out_dir/model.pt2``: ``torch.export`` of an eval-mode ``model`` for windows
    of ``max_neighbors`` neighbours (the sampler's)."""
    was_training = model.training
    model.eval()
    try:
        history: Any = model.history_steps
        inputs, dims = example_inputs(model, int(history), max_neighbors)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=_FLAT_WEIGHTS, category=UserWarning)
            program = torch.export.export(Traced(model), inputs, dynamic_shapes=(dims,))
    finally:
        model.train(was_training)
    path = out_dir / PROGRAM_FILE
    torch.export.save(program, str(path))
    return path


class ProgramModel(nn.Module):
    """A loaded ``model.pt2`` with the forward of the model it was exported from: checks,
    then the program, then PredictionTensors."""

    def __init__(self, program: nn.Module, input_form: str, history_steps: int) -> None:
        super().__init__()
        self.program = program
        self.input_form = input_form
        self.history_steps = history_steps

    def forward(self, *inputs: Tensor) -> PredictionTensors:
        if self.input_form == "scene":
            kin, saf, beh, mask, heading, neighbors, targets = inputs
            check_scene_inputs(kin, saf, beh, mask, heading, neighbors, targets, self.history_steps)
        else:
            check_inputs(inputs[0], inputs[1], inputs[2], self.history_steps)
        return PredictionTensors(*self.program(*inputs))


def load_program(path: Path, input_form: str, history_steps: int) -> ProgramModel:
    """``path/model.pt2`` as a :class:`ProgramModel`; ValueError if it cannot be read."""
    file = path / PROGRAM_FILE
    if not file.is_file():
        raise ValueError(f"{path}: no {PROGRAM_FILE} (export with --program)")
    try:
        program = torch.export.load(str(file)).module()
    except Exception as exc:  # torch raises many types for a corrupt archive
        raise ValueError(f"{file}: cannot load the exported program: {exc}") from exc
    return ProgramModel(program, input_form, history_steps)  # exported in eval mode
