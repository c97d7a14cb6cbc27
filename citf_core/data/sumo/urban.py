"""The urban arterial of a SUMO scenario (``UrbanShape``) as a ``RoadPlan``.

Layout: a two-way arterial along x (eastbound ``eb_*`` south of y = 0, westbound ``wb_*``
north of it, a 3.2 m median between) crossed by two-way streets at
``x_k = spacing * (k + 1)``, each crossing a signalised node ``i{k}`` (SUMO static
program, ``cycle_s``). Before every crossing, each arterial approach widens by one lane
into the median: the left-turn pocket (edges ``eb_pocket{k}``, ``wb_pocket{k}``). The
median is what keeps the through lanes straight where the pocket begins.

Lane numbers are read from the built net (1 = leftmost of each edge), the rule the
CommonRoad lanelet maps of the real Lankershim scenes follow too: where a pocket opens,
the through lanes' numbers grow by one without a lane change; the calibration counts only
lane-id steps that come with a lateral movement.
"""

from __future__ import annotations

from citf_core.data.sumo.plan import LANE_WIDTH_M, Edge, RoadPlan, Route
from citf_core.data.sumo.shapes import UrbanShape

HALF_MEDIAN_M = LANE_WIDTH_M / 2


def crossing_x_m(shape: UrbanShape) -> list[float]:
    """x (m) of every crossing; the arterial runs from 0 to one spacing past the last."""
    return [shape.spacing_m * (k + 1) for k in range(shape.intersections)]


def urban_plan(shape: UrbanShape) -> RoadPlan:
    """Nodes, edges, signal options and weighted trips of the arterial."""
    xs = crossing_x_m(shape)
    end_x = xs[-1] + shape.spacing_m
    plan = RoadPlan("urban")
    plan.nodes = [("w", 0.0, 0.0, "priority"), ("e", end_x, 0.0, "priority")]
    for k, x in enumerate(xs):
        plan.nodes += [
            (f"i{k}", x, 0.0, "traffic_light"),
            (f"pw{k}", x - shape.pocket_m, 0.0, "priority"),
            (f"pe{k}", x + shape.pocket_m, 0.0, "priority"),
            (f"n{k}", x, shape.cross_street_m, "priority"),
            (f"s{k}", x, -shape.cross_street_m, "priority"),
        ]
    plan.edges = _arterial(shape, xs, end_x) + _cross_streets(shape, xs)
    plan.netconvert_options = (
        "--tls.default-type",
        "static",
        "--tls.cycle.time",
        str(shape.cycle_s),
        "--tls.yellow.time",
        "3",
    )
    plan.routes = _trips(shape)
    plan.entries = {
        r.origin: "cross" if r.origin.startswith(("nb_in", "sb_in")) else "main"
        for r in plan.routes
    }
    return plan


def _line(x0: float, x1: float, y: float) -> str:
    return f"{x0:g},{y:g} {x1:g},{y:g}"


def _arterial(shape: UrbanShape, xs: list[float], end_x: float) -> list[Edge]:
    # Lanes spread to the right of an edge's line: eastbound lines at y = -half median
    # (lanes to the south), a pocket's line half a median north of y = 0 so its extra
    # lane fills the median; westbound mirrored.
    n, v, last = shape.lanes, shape.speed_limit_mps, len(xs) - 1
    edges = []
    for k, x in enumerate(xs):
        p = shape.pocket_m
        west_x, west_node = (xs[k - 1], f"i{k - 1}") if k else (0.0, "w")
        edges.append(
            Edge(f"eb_link{k}", west_node, f"pw{k}", n, v, _line(west_x, x - p, -HALF_MEDIAN_M))
        )
        edges.append(
            Edge(f"eb_pocket{k}", f"pw{k}", f"i{k}", n + 1, v, _line(x - p, x, HALF_MEDIAN_M))
        )
        east_x, east_node = (xs[k + 1], f"i{k + 1}") if k < last else (end_x, "e")
        edges.append(
            Edge(f"wb_link{k}", east_node, f"pe{k}", n, v, _line(east_x, x + p, HALF_MEDIAN_M))
        )
        edges.append(
            Edge(f"wb_pocket{k}", f"pe{k}", f"i{k}", n + 1, v, _line(x + p, x, -HALF_MEDIAN_M))
        )
    edges.append(Edge("eb_out", f"i{last}", "e", n, v, _line(xs[-1], end_x, -HALF_MEDIAN_M)))
    edges.append(Edge("wb_out", "i0", "w", n, v, _line(xs[0], 0.0, HALF_MEDIAN_M)))
    return edges


def _cross_streets(shape: UrbanShape, xs: list[float]) -> list[Edge]:
    m, v = shape.cross_lanes, shape.cross_speed_mps
    edges = []
    for k in range(len(xs)):
        edges += [
            Edge(f"nb_in{k}", f"s{k}", f"i{k}", m, v),
            Edge(f"nb_out{k}", f"i{k}", f"n{k}", m, v),
            Edge(f"sb_in{k}", f"n{k}", f"i{k}", m, v),
            Edge(f"sb_out{k}", f"i{k}", f"s{k}", m, v),
        ]
    return edges


def _trips(shape: UrbanShape) -> list[Route]:
    """Origin-destination pairs; SUMO routes each vehicle (``<trip>``) on the arterial."""
    share = shape.turn_share
    ks = list(range(shape.intersections))
    routes = []
    for origin, order, left, right, through in (
        ("eb_link0", ks, "nb_out", "sb_out", "eb_out"),
        (f"wb_link{ks[-1]}", ks[::-1], "sb_out", "nb_out", "wb_out"),
    ):
        stay = 1.0
        for k in order:
            routes += [
                Route(origin, (origin, f"{left}{k}"), stay * share / 2, trip=True),
                Route(origin, (origin, f"{right}{k}"), stay * share / 2, trip=True),
            ]
            stay *= 1 - share
        routes.append(Route(origin, (origin, through), stay, trip=True))
    for k in ks:  # cross streets: half straight on, a quarter each way onto the arterial
        routes += [
            Route(f"nb_in{k}", (f"nb_in{k}", f"nb_out{k}"), 0.5, trip=True),
            Route(f"nb_in{k}", (f"nb_in{k}", "eb_out"), 0.25, trip=True),
            Route(f"nb_in{k}", (f"nb_in{k}", "wb_out"), 0.25, trip=True),
            Route(f"sb_in{k}", (f"sb_in{k}", f"sb_out{k}"), 0.5, trip=True),
            Route(f"sb_in{k}", (f"sb_in{k}", "wb_out"), 0.25, trip=True),
            Route(f"sb_in{k}", (f"sb_in{k}", "eb_out"), 0.25, trip=True),
        ]
    return [r for r in routes if r.weight > 0]
