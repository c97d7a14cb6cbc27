"""ONNX export beside the TorchScript (``model.onnx``) and its ONNX Runtime loader.

The graph is the scene-centric model's unchecked forward
(:class:`citf_core.model.program.Traced`), exported through ``torch.export`` with dynamic
vehicles V and targets B, so the masking and gathers stay in the graph and the ablation
branches are fixed at export.
ONNX Runtime runs each recurrent layer as one operator, so a forward makes fewer calls
than TorchScript's interpreter.
:class:`OnnxModel` runs the input checks in Python first, as :class:`ProgramModel` does.
"""

from __future__ import annotations

import contextlib
import io
import logging
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
from torch import Tensor, nn

from citf_core.model.inputs import check_scene_inputs, wants_scene
from citf_core.model.prediction import PredictionTensors
from citf_core.model.program import Traced, example_inputs

if TYPE_CHECKING:
    import onnxruntime

ONNX_FILE = "model.onnx"
# the exporter's warnings about the LSTMs' flat weights (rebuilt from the registered
# parameters) and about torch's own deprecated internals; the graph is checked against
# the TorchScript on a forward whenever it is loaded
_EXPORT_NOISE = (
    r"The tensor attributes .*_flat_weights",
    r".*torchvision.*",
    r"# The axis name: .* will not be used",
    r"_check_is_size will be removed",
    r"`isinstance\(treespec, LeafSpec\)` is deprecated",
)


def export_onnx(model: nn.Module, out_dir: Path, max_neighbors: int) -> Path:
    """Write ``out_dir/model.onnx``: the ONNX graph of an eval-mode scene-centric ``model``
    for neighbour tables of ``max_neighbors`` columns (the sampler's); ValueError for the
    other forms (the paper form's ``cdist`` has no ONNX function)."""
    if not wants_scene(model):
        raise ValueError("ONNX export is for the scene-centric model (kind citf-scene) only")
    was_training = model.training
    model.eval()
    try:
        history: Any = model.history_steps
        inputs, dims = example_inputs(model, int(history), max_neighbors)
        with warnings.catch_warnings():
            for message in _EXPORT_NOISE:
                warnings.filterwarnings("ignore", message=message)
            # the exporter prints its progress and logs the operators it skips
            with contextlib.redirect_stdout(io.StringIO()), _quiet_registry():
                program = torch.onnx.export(
                    Traced(model).eval(),
                    inputs,
                    dynamic_shapes=(dims,),
                    dynamo=True,
                    optimize=True,
                    verbose=False,
                )
    finally:
        model.train(was_training)
    if program is None:  # only the legacy exporter returns None
        raise RuntimeError("torch.onnx.export returned no program")
    path = out_dir / ONNX_FILE
    program.save(str(path))
    return path


@contextlib.contextmanager
def _quiet_registry() -> Iterator[None]:
    """Silence the exporter's operator registry, which logs a warning for each torchvision
    operator it cannot register (this model uses none)."""
    logger = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def session_options(threads: int, spin: bool = True) -> onnxruntime.SessionOptions:
    """ONNX Runtime options for ``threads`` intra-op threads, operators run one after the
    other, every graph optimisation on; ``spin=False`` lets the threads sleep between
    operators (benchmarks only)."""
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = onnxruntime.GraphOptimizationLevel.ORT_ENABLE_ALL
    # spinning between operators keeps the pool's threads awake through a forward, which
    # made the service's forward faster (docs/performance.md)
    options.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin else "0")
    options.log_severity_level = 3  # errors only: the optimiser's notes are not for users
    return options


class OnnxModel(nn.Module):
    """A loaded ``model.onnx`` with the forward of the model it was exported from: checks,
    then ONNX Runtime on the tensors' memory, then PredictionTensors."""

    def __init__(
        self, session: onnxruntime.InferenceSession, history_steps: int, threads: int = 1
    ) -> None:
        super().__init__()
        self.session = session
        self.input_names = [i.name for i in session.get_inputs()]
        self.input_form = "scene"
        self.history_steps = history_steps
        self.threads = threads  # the session's intra-op threads

    def forward(self, *inputs: Tensor) -> PredictionTensors:
        if len(inputs) != len(self.input_names):
            raise ValueError(f"model takes {len(self.input_names)} tensors, got {len(inputs)}")
        kin, saf, beh, mask, heading, neighbors, targets = inputs
        check_scene_inputs(kin, saf, beh, mask, heading, neighbors, targets, self.history_steps)
        return self.run_unchecked(inputs)

    def run_unchecked(self, inputs: tuple[Tensor, ...]) -> PredictionTensors:
        """The graph on inputs already checked (:func:`check_scene_inputs`)."""
        pairs = zip(self.input_names, inputs, strict=True)
        feed = {name: t.detach().contiguous().numpy() for name, t in pairs}
        outputs: list[Any] = self.session.run(None, feed)
        return PredictionTensors(*(torch.from_numpy(o) for o in outputs))


def load_onnx(path: Path, history_steps: int, threads: int | None = None) -> OnnxModel:
    """``path/model.onnx`` in an ONNX Runtime session of ``threads`` intra-op threads
    (torch's thread count by default); ValueError if it is missing or cannot be read."""
    file = path / ONNX_FILE
    if not file.is_file():
        raise ValueError(f"{path}: no {ONNX_FILE} (export with --onnx)")
    import onnxruntime

    threads = threads or torch.get_num_threads()
    options = session_options(threads)
    try:
        session = onnxruntime.InferenceSession(
            str(file), options, providers=["CPUExecutionProvider"]
        )
    except Exception as exc:  # onnxruntime raises its own types for a corrupt graph
        raise ValueError(f"{file}: cannot load the ONNX model: {exc}") from exc
    return OnnxModel(session, history_steps, threads)
