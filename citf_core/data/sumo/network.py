"""The highway of the SUMO scenario, built offline by ``netconvert`` from plain XML.

Layout (x in m, traffic to +x; SUMO lane index 0 is the rightmost)::

    main_in (4 lanes, 0-1500) --+-- merge_zone (5 lanes, 1500-1800) -- pre_drop (4 lanes,
    ramp (1 lane, 900-1500) ---/    acceleration lane ends at 1800      1800-3000)
        -- bottleneck (3 lanes, 3000-4000): the rightmost lane drops at 3000

The on-ramp merge and the lane drop on the right make two bottlenecks, so a demand a
little above the 3-lane capacity gives free flow upstream and stop-and-go in the queue.
Lanes are added and dropped on the right so that counting lanes from the left (the
canonical ``lane_id``) never changes along the road: only real lane changes change it.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from citf_core.data.sumo.binaries import sumo_binary, sumo_env

SPEED_LIMIT_MPS = 33.33  # 120 km/h
RAMP_SPEED_MPS = 22.22
NODES = (("start", 0, 0), ("ramp_start", 900, -60), ("merge", 1500, 0),
         ("acc_end", 1800, 0), ("drop", 3000, 0), ("end", 4000, 0))  # fmt: skip
EDGES = (("main_in", "start", "merge", 4, SPEED_LIMIT_MPS),
         ("ramp", "ramp_start", "merge", 1, RAMP_SPEED_MPS),
         ("merge_zone", "merge", "acc_end", 5, SPEED_LIMIT_MPS),
         ("pre_drop", "acc_end", "drop", 4, SPEED_LIMIT_MPS),
         ("bottleneck", "drop", "end", 3, SPEED_LIMIT_MPS))  # fmt: skip
# (from edge, to edge, [(from lane, to lane)]); a lane without a connection ends there.
CONNECTIONS = (("ramp", "merge_zone", [(0, 0)]),
               ("main_in", "merge_zone", [(i, i + 1) for i in range(4)]),
               ("merge_zone", "pre_drop", [(i + 1, i) for i in range(4)]),
               ("pre_drop", "bottleneck", [(i + 1, i) for i in range(3)]))  # fmt: skip
# Lanes spread to the right of an edge's line, so the ramp's line must end where the
# merge zone's rightmost lane starts (4 lanes x 3.2 m to the right of the main line), and
# approach almost parallel; otherwise the junction bends ramp vehicles sideways by ~14 m.
LANE_WIDTH_M = 3.2
RAMP_SHAPE = "900,-60 1300,-16 1500,-12.8"
MAIN_ROUTE = ("main_in", "merge_zone", "pre_drop", "bottleneck")
RAMP_ROUTE = ("ramp", "merge_zone", "pre_drop", "bottleneck")


def lane_ids() -> dict[str, int]:
    """Canonical lane (1 = leftmost) of every lane of the network, by SUMO lane id.

    The ramp's one lane continues as the rightmost lane (5) of the merge zone and gets
    that number, so entering from the ramp is not a lane change.
    """
    lanes = {f"{e}_{i}": n - i for e, _, _, n, _ in EDGES for i in range(n)}
    lanes["ramp_0"] = lanes["merge_zone_0"]
    return lanes


def write_plain_xml(out_dir: Path) -> tuple[Path, Path, Path]:
    """Write the nodes, edges and connections files; returns their paths."""
    nodes = out_dir / "highway.nod.xml"
    edges = out_dir / "highway.edg.xml"
    cons = out_dir / "highway.con.xml"
    nodes.write_text(
        "<nodes>\n"
        + "".join(f'  <node id="{n}" x="{x}" y="{y}"/>\n' for n, x, y in NODES)
        + "</nodes>\n"
    )
    edges.write_text(
        "<edges>\n"
        + "".join(
            f'  <edge id="{e}" from="{a}" to="{b}" numLanes="{n}" speed="{v}" '
            f'width="{LANE_WIDTH_M}"{_shape(e)}/>\n'
            for e, a, b, n, v in EDGES
        )
        + "</edges>\n"
    )
    cons.write_text(
        "<connections>\n"
        + "".join(
            f'  <connection from="{a}" to="{b}" fromLane="{i}" toLane="{j}"/>\n'
            for a, b, pairs in CONNECTIONS
            for i, j in pairs
        )
        + "</connections>\n"
    )
    return nodes, edges, cons


def _shape(edge: str) -> str:
    return f' shape="{RAMP_SHAPE}"' if edge == "ramp" else ""


def build_network(out_dir: Path) -> tuple[Path, list[str]]:
    """Run netconvert into ``out_dir``; returns the ``.net.xml`` path and the command."""
    nodes, edges, cons = write_plain_xml(out_dir)
    net = out_dir / "highway.net.xml"
    cmd = [
        sumo_binary("netconvert"), "--node-files", str(nodes), "--edge-files", str(edges),
        "--connection-files", str(cons), "--output-file", str(net),
        "--no-turnarounds", "true", "--offset.disable-normalization", "true",
    ]  # fmt: skip
    result = subprocess.run(cmd, env=sumo_env(), capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"netconvert failed: {result.stderr.strip().splitlines()[-1:]}")
    return net, cmd
