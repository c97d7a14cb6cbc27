"""A road network as netconvert's plain XML inputs, plus the lane numbering and routes.

Both scenario builders (``network.py``, ``urban.py``) produce a ``RoadPlan``; writing and
building it is shared, so the staging, the command and its error are the same for both.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from citf_core.data.sumo.binaries import sumo_binary, sumo_env

LANE_WIDTH_M = 3.2


@dataclass(frozen=True)
class Edge:
    """One edge: id, from/to node, lane count, speed (m/s) and optional shape string."""

    edge_id: str
    from_node: str
    to_node: str
    lanes: int
    speed_mps: float
    shape: str = ""


@dataclass(frozen=True)
class Route:
    """Vehicles entering at ``origin`` take ``edges`` with relative ``weight``.

    With ``trip``, ``edges`` is ``(origin, destination)`` and SUMO finds the way itself.
    """

    origin: str
    edges: tuple[str, ...]
    weight: float
    trip: bool = False


@dataclass
class RoadPlan:
    """Nodes ``(id, x, y, type)``, edges, lane connections and what the demand needs.

    ``connections`` are ``(from edge, to edge, from lane, to lane)`` in SUMO lane indices
    (0 = rightmost); when empty, netconvert guesses them. ``lane_ids`` is the canonical
    lane (1 = leftmost) of every SUMO lane id; ``None`` means: read it from the net.
    ``entries`` names the kind of every origin edge (``main``, ``ramp``, ``cross``), which
    says which of the configured flows enters there.
    """

    name: str
    nodes: list[tuple[str, float, float, str]] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)
    connections: list[tuple[str, str, int, int]] = field(default_factory=list)
    routes: list[Route] = field(default_factory=list)
    lane_ids: dict[str, int] | None = None
    entries: dict[str, str] = field(default_factory=dict)
    netconvert_options: tuple[str, ...] = ()

    def lane_counts(self) -> dict[str, int]:
        """``{edge id: lanes}``."""
        return {e.edge_id: e.lanes for e in self.edges}


def _write_elements(path: Path, root: str, elements: list[str]) -> Path:
    """``<root>`` holding one element per line, written to ``path``."""
    path.write_text(f"<{root}>\n" + "".join(f"  {e}\n" for e in elements) + f"</{root}>\n")
    return path


def write_plain_xml(plan: RoadPlan, out_dir: Path) -> list[Path]:
    """Write the nodes, edges and (if any) connections files; returns their paths."""
    nodes = [f'<node id="{n}" x="{x:g}" y="{y:g}" type="{kind}"/>' for n, x, y, kind in plan.nodes]
    edges = [
        f'<edge id="{e.edge_id}" from="{e.from_node}" to="{e.to_node}" '
        f'numLanes="{e.lanes}" speed="{e.speed_mps:g}" width="{LANE_WIDTH_M}"'
        + (f' shape="{e.shape}"' if e.shape else "")
        + "/>"
        for e in plan.edges
    ]
    files = [
        _write_elements(out_dir / f"{plan.name}.nod.xml", "nodes", nodes),
        _write_elements(out_dir / f"{plan.name}.edg.xml", "edges", edges),
    ]
    if plan.connections:
        cons = [
            f'<connection from="{a}" to="{b}" fromLane="{i}" toLane="{j}"/>'
            for a, b, i, j in plan.connections
        ]
        files.append(_write_elements(out_dir / f"{plan.name}.con.xml", "connections", cons))
    return files


def build_plan(plan: RoadPlan, out_dir: Path) -> tuple[Path, list[str]]:
    """Run netconvert on the plan into ``out_dir``; returns the net path and the command.

    Raises ``RuntimeError`` with netconvert's last error line when it refuses the plan.
    """
    files = write_plain_xml(plan, out_dir)
    net = out_dir / f"{plan.name}.net.xml"
    kinds = ("--node-files", "--edge-files", "--connection-files")
    cmd = [sumo_binary("netconvert")]
    for flag, path in zip(kinds, files, strict=False):
        cmd += [flag, str(path)]
    cmd += [
        "--output-file",
        str(net),
        "--no-turnarounds",
        "true",
        "--offset.disable-normalization",
        "true",
        *plan.netconvert_options,
    ]
    result = subprocess.run(cmd, env=sumo_env(), capture_output=True, text=True, check=False)
    if result.returncode != 0:
        errors = [ln for ln in result.stderr.splitlines() if ln.strip()]
        raise RuntimeError(f"netconvert failed: {errors[-1] if errors else 'no output'}")
    return net, cmd
