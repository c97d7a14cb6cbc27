"""The highway of a SUMO scenario (``HighwayShape``) as a ``RoadPlan`` for netconvert.

Layout (x in m, traffic to +x along y = 0; SUMO lane index 0 is the rightmost): the main
road is cut at every event into edges ``h0, h1, ...``; an on-ramp ``onJ`` joins as an
extra right lane that ends after the acceleration lane, an off-ramp ``offJ`` leaves from
an extra right (deceleration) lane, and a lane drop ends the rightmost lane. The default
shape is 4 lanes, an on-ramp at 1.5 km and a drop to 3 lanes at 3 km of 4 km, so a demand
a little above the 3-lane capacity gives free flow upstream and stop-and-go in the queue.

Lanes are added and dropped on the right so that counting lanes from the left (the
canonical ``lane_id``) never changes along the road: only real lane changes change it.
A ramp's lane gets the number of the main-road lane it becomes (or came from), so
entering or leaving by a ramp is not a lane change.
"""

from __future__ import annotations

from citf_core.data.sumo.plan import LANE_WIDTH_M, Edge, RoadPlan, Route
from citf_core.data.sumo.shapes import HighwayShape

RAMP_LENGTH_M = 600.0  # along x; the ramp bends in over its last 200 m
RAMP_OFFSET_M = 47.2  # lateral distance of the ramp's far end from the main road's edge


def breakpoints_m(shape: HighwayShape) -> list[float]:
    """Sorted x (m) where the main road's lane count can change, ends included."""
    points = {0.0, shape.length_m, *shape.lane_drops_m}
    for x in shape.on_ramps_m:
        points |= {x, x + shape.acceleration_lane_m}
    for x in shape.off_ramps_m:
        points |= {x - shape.deceleration_lane_m, x}
    return sorted(points)


def section_lanes(shape: HighwayShape, start_m: float) -> int:
    """Main-road lanes of the section that starts at ``start_m``."""
    lanes = shape.lanes - sum(x <= start_m for x in shape.lane_drops_m)
    lanes += sum(x <= start_m < x + shape.acceleration_lane_m for x in shape.on_ramps_m)
    lanes += sum(x - shape.deceleration_lane_m <= start_m < x for x in shape.off_ramps_m)
    return lanes


def highway_plan(shape: HighwayShape) -> RoadPlan:
    """Nodes, edges, connections, canonical lanes and weighted routes of the highway."""
    points = breakpoints_m(shape)
    plan = RoadPlan("highway")
    plan.nodes = [(f"n{k}", x, 0.0, "priority") for k, x in enumerate(points)]
    lanes = [section_lanes(shape, a) for a in points[:-1]]
    plan.edges = [
        Edge(f"h{k}", f"n{k}", f"n{k + 1}", n, shape.speed_limit_mps) for k, n in enumerate(lanes)
    ]
    for k in range(len(lanes) - 1):  # lane c from the left continues as lane c
        plan.connections += [
            (f"h{k}", f"h{k + 1}", lanes[k] - c, lanes[k + 1] - c)
            for c in range(1, min(lanes[k], lanes[k + 1]) + 1)
        ]
    plan.lane_ids = {f"h{k}_{i}": n - i for k, n in enumerate(lanes) for i in range(n)}
    _add_ramps(shape, plan, points, lanes)
    plan.routes = _routes(shape, points, lanes)
    plan.entries = {"h0": "main"} | {f"on{j}": "ramp" for j in range(len(shape.on_ramps_m))}
    return plan


def _add_ramps(shape: HighwayShape, plan: RoadPlan, points: list[float], lanes: list[int]) -> None:
    # A ramp's line must meet the main road where its extra right lane starts (lanes
    # spread to the right of an edge's line) and approach almost parallel; otherwise the
    # junction bends ramp vehicles sideways.
    assert plan.lane_ids is not None
    for j, x in enumerate(shape.on_ramps_m):
        k = points.index(x)  # the merge section h{k} has the ramp's lane as its lane 0
        y = -lanes[k - 1] * LANE_WIDTH_M
        x0 = x - RAMP_LENGTH_M
        plan.nodes.append((f"on{j}_start", x0, y - RAMP_OFFSET_M, "priority"))
        ramp_shape = f"{x0:g},{y - RAMP_OFFSET_M:g} {x - 200:g},{y - LANE_WIDTH_M:g} {x:g},{y:g}"
        plan.edges.append(
            Edge(f"on{j}", f"on{j}_start", f"n{k}", 1, shape.ramp_speed_mps, ramp_shape)
        )
        plan.connections.append((f"on{j}", f"h{k}", 0, 0))
        plan.lane_ids[f"on{j}_0"] = lanes[k]
    for j, x in enumerate(shape.off_ramps_m):
        k = points.index(x)  # the deceleration section h{k-1} ends at the diverge node n{k}
        y = -lanes[k] * LANE_WIDTH_M
        x1 = x + RAMP_LENGTH_M
        plan.nodes.append((f"off{j}_end", x1, y - RAMP_OFFSET_M, "priority"))
        ramp_shape = f"{x:g},{y:g} {x + 200:g},{y - LANE_WIDTH_M:g} {x1:g},{y - RAMP_OFFSET_M:g}"
        plan.edges.append(
            Edge(f"off{j}", f"n{k}", f"off{j}_end", 1, shape.ramp_speed_mps, ramp_shape)
        )
        plan.connections.append((f"h{k - 1}", f"off{j}", 0, 0))
        plan.lane_ids[f"off{j}_0"] = lanes[k - 1]


def _routes(shape: HighwayShape, points: list[float], lanes: list[int]) -> list[Route]:
    """From each entry, one route per exit; each passed off-ramp takes ``exit_share``."""
    exits = {points.index(x): j for j, x in enumerate(shape.off_ramps_m)}  # node -> ramp
    entries = [("h0", 0)] + [(f"on{j}", points.index(x)) for j, x in enumerate(shape.on_ramps_m)]
    routes = []
    for origin, first in entries:
        head = [origin] if origin != "h0" else []
        stay = 1.0
        for k in range(first, len(lanes)):
            if k in exits and k > first:
                edges = (*head, *(f"h{i}" for i in range(first, k)), f"off{exits[k]}")
                routes.append(Route(origin, edges, stay * shape.exit_share))
                stay *= 1 - shape.exit_share
        through = (*head, *(f"h{i}" for i in range(first, len(lanes))))
        routes.append(Route(origin, through, stay))
    return [r for r in routes if r.weight > 0]
