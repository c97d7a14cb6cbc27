"""Inter-op parallel inference: one batch split by rows over TorchScript fork tasks.

Small per-target ops do not split well across intra-op threads (each op pays a barrier,
and on a busy machine a descheduled worker stalls every op). Splitting the *batch* into
``parts`` row chunks and running the model on each in a ``torch.jit.fork`` task has one
join per forward instead. Rows are independent in every model of this package (targets
never attend to each other), so the result equals the unsplit forward up to float
rounding. ``fork`` only runs in parallel inside TorchScript, hence the scripted wrapper.
A scene-centric model's targets share the scene's vehicles: :class:`SceneSplit` divides
the targets, and every task encodes all vehicles again (the per-target part is the
larger one).
"""

# No `from __future__ import annotations`: TorchScript reads the annotations below.
import torch
from torch import Tensor, nn

Outputs = tuple[Tensor, Tensor, Tensor, Tensor, Tensor, Tensor]


def concat_outputs(outs: list[Outputs]) -> Outputs:
    """The six PredictionTensors outputs of row chunks, concatenated in order."""
    return (
        torch.cat([o[0] for o in outs]),
        torch.cat([o[1] for o in outs]),
        torch.cat([o[2] for o in outs]),
        torch.cat([o[3] for o in outs]),
        torch.cat([o[4] for o in outs]),
        torch.cat([o[5] for o in outs]),
    )


class RowSplit(nn.Module):
    """model(kinematics, safety, behaviour, agent_mask, history_mask) over row chunks of
    at least ``min_rows`` targets, ``parts`` at most, in parallel; B < 2 * min_rows runs
    the model once. Returns the six outputs of PredictionTensors, concatenated."""

    def __init__(self, model: nn.Module, parts: int, min_rows: int = 4) -> None:
        super().__init__()
        if parts < 1 or min_rows < 1:
            raise ValueError("parts and min_rows must be at least 1")
        self.model = model
        self.parts = parts
        self.min_rows = min_rows

    def _run(self, kin: Tensor, saf: Tensor, beh: Tensor, agents: Tensor, hist: Tensor) -> Outputs:
        out = self.model(kin, saf, beh, agents, hist)
        return out[0], out[1], out[2], out[3], out[4], out[5]

    def forward(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        agent_mask: Tensor,
        history_mask: Tensor,
    ) -> Outputs:
        b = kinematics.shape[0]
        parts = min(self.parts, b // self.min_rows)
        if parts <= 1:
            return self._run(kinematics, safety, behaviour, agent_mask, history_mask)
        chunk = (b + parts - 1) // parts
        futures: list[torch.jit.Future[Outputs]] = []
        for start in range(chunk, b, chunk):
            end = start + chunk
            futures.append(
                torch.jit.fork(
                    self._run,
                    kinematics[start:end],
                    safety[start:end],
                    behaviour[start:end],
                    agent_mask[start:end],
                    history_mask[start:end],
                )
            )
        first = self._run(
            kinematics[:chunk],
            safety[:chunk],
            behaviour[:chunk],
            agent_mask[:chunk],
            history_mask[:chunk],
        )
        return concat_outputs([first] + [torch.jit.wait(f) for f in futures])


def row_split(module: nn.Module, parts: int, min_rows: int = 4) -> torch.jit.ScriptModule:
    """The scripted RowSplit of a (scripted or scriptable) model."""
    scripted: torch.jit.ScriptModule = torch.jit.script(RowSplit(module, parts, min_rows))
    return scripted


class SceneSplit(nn.Module):
    """A scene-centric model over chunks of its targets (at least ``min_rows`` each,
    ``parts`` at most) in parallel fork tasks; each task encodes every vehicle, so only
    the per-target work is divided. Returns the six outputs of PredictionTensors."""

    def __init__(self, model: nn.Module, parts: int, min_rows: int = 4) -> None:
        super().__init__()
        if parts < 1 or min_rows < 1:
            raise ValueError("parts and min_rows must be at least 1")
        self.model = model
        self.parts = parts
        self.min_rows = min_rows
        self.input_form = "scene"

    def _run(
        self,
        kin: Tensor,
        saf: Tensor,
        beh: Tensor,
        hist: Tensor,
        heading: Tensor,
        neighbors: Tensor,
        targets: Tensor,
    ) -> Outputs:
        out = self.model(kin, saf, beh, hist, heading, neighbors, targets)
        return out[0], out[1], out[2], out[3], out[4], out[5]

    def forward(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        history_mask: Tensor,
        vehicle_heading_rad: Tensor,
        neighbors: Tensor,
        targets: Tensor,
    ) -> Outputs:
        b = targets.shape[0]
        parts = min(self.parts, b // self.min_rows)
        scene = (kinematics, safety, behaviour, history_mask, vehicle_heading_rad, neighbors)
        if parts <= 1:
            return self._run(*scene, targets)
        chunk = (b + parts - 1) // parts
        futures: list[torch.jit.Future[Outputs]] = []
        for start in range(chunk, b, chunk):
            futures.append(torch.jit.fork(self._run, *scene, targets[start : start + chunk]))
        outs = [self._run(*scene, targets[:chunk])] + [torch.jit.wait(f) for f in futures]
        return concat_outputs(outs)


def scene_split(module: nn.Module, parts: int, min_rows: int = 4) -> torch.jit.ScriptModule:
    """The scripted SceneSplit of a (scripted or scriptable) scene-centric model."""
    scripted: torch.jit.ScriptModule = torch.jit.script(SceneSplit(module, parts, min_rows))
    return scripted
