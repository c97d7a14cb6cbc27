"""Vehicles of the scenario and their drivers, drawn from a seeded generator.

Vehicles are written one by one (not as SUMO ``<flow>``), so the demand is fixed by the
seed here and SUMO's own seed only drives its dawdling and lane-change randomness.
Arrivals on each entry are a Poisson process at the entry's flow; each vehicle picks one
of the entry's routes by weight and gets its own vType (``DriverType`` ``name@number``)
with its own draw of the driver parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from citf_core.data.sumo.config import DriverType, SumoScenarioConfig
from citf_core.data.sumo.plan import RoadPlan, Route

VARIED = (
    "accel_mps2",
    "decel_mps2",
    "tau_s",
    "sigma",
    "min_gap_m",
    "lc_assertive",
    "lc_cooperative",
    "lc_speed_gain",
)


@dataclass(frozen=True)
class Departure:
    """One vehicle: id, depart time in s, route index in the plan and its driver."""

    vehicle_id: str
    depart_s: float
    route: int
    driver: DriverType


def entry_flow_veh_per_h(config: SumoScenarioConfig, kind: str) -> float:
    """The configured flow (veh/h) of one entry of kind ``main``, ``ramp`` or ``cross``."""
    if kind == "main":
        return config.flow_veh_per_h
    if kind == "ramp":
        return config.ramp_flow_veh_per_h
    return config.urban.cross_flow_veh_per_h


def vary_driver(d: DriverType, number: int, rng: np.random.Generator) -> DriverType:
    """Driver ``d`` with its own parameters (see ``DriverType``), named ``name@number``."""
    factors = np.clip(
        rng.normal(1.0, d.variation, len(VARIED)), 1 - 2 * d.variation, 1 + 2 * d.variation
    )
    values = {k: round(getattr(d, k) * f, 3) for k, f in zip(VARIED, factors, strict=True)}
    values["sigma"] = min(values["sigma"], 1.0)
    return replace(d, name=f"{d.name}@{number}", **values)


def draw_departures(config: SumoScenarioConfig, plan: RoadPlan) -> list[Departure]:
    """Poisson departures on every entry of ``plan``, sorted by time."""
    rng = np.random.default_rng(config.seed)
    horizon_s = config.minutes * 60.0
    weights = np.array([d.fraction for d in config.driver_types])
    drafts: list[tuple[float, str, int, DriverType]] = []
    for origin, kind in plan.entries.items():
        flow = entry_flow_veh_per_h(config, kind)
        routes = [i for i, r in enumerate(plan.routes) if r.origin == origin]
        if flow <= 0 or not routes:
            continue
        gaps = rng.exponential(3600.0 / flow, size=int(flow * horizon_s / 3600.0 * 1.5) + 10)
        times = np.cumsum(gaps)
        times = times[times < horizon_s]
        types = rng.choice(len(weights), size=len(times), p=weights / weights.sum())
        route_p = np.array([plan.routes[i].weight for i in routes])
        picks = rng.choice(routes, size=len(times), p=route_p / route_p.sum())
        drafts += [
            (round(float(t), 1), f"{origin}.{i}", int(r), config.driver_types[k])
            for i, (t, k, r) in enumerate(zip(times, types, picks, strict=True))
        ]
    drafts.sort(key=lambda d: (d[0], d[1]))
    return [Departure(vid, t, r, vary_driver(d, n, rng)) for n, (t, vid, r, d) in enumerate(drafts)]


def _vtype_xml(d: DriverType, config: SumoScenarioConfig) -> str:
    return (
        f'  <vType id="{d.name}" vClass="{d.vclass}" length="{d.length_m}" width="{d.width_m}" '
        f'carFollowModel="{config.car_follow_model}" accel="{d.accel_mps2}" decel="{d.decel_mps2}" '
        f'tau="{d.tau_s}" sigma="{d.sigma}" minGap="{d.min_gap_m}" '
        f'speedFactor="{d.speed_factor}" maxSpeed="{d.max_speed_mps}" '
        f'lcAssertive="{d.lc_assertive}" lcCooperative="{d.lc_cooperative}" '
        f'lcSpeedGain="{d.lc_speed_gain}" maxSpeedLat="{config.max_lateral_speed_mps}"/>\n'
    )


def _vehicle_xml(v: Departure, route: Route) -> str:
    # departSpeed="max" inserts at the highest safe speed; "desired" forced emergency
    # braking right after insertion in dense traffic.
    common = (
        f'id="{v.vehicle_id}" type="{v.driver.name}" depart="{v.depart_s:.1f}" '
        'departLane="best" departSpeed="max"'
    )
    if route.trip:
        return f'  <trip {common} from="{route.edges[0]}" to="{route.edges[1]}"/>\n'
    return f'  <vehicle {common} route="r{v.route}"/>\n'


def write_routes(config: SumoScenarioConfig, plan: RoadPlan, path: Path) -> list[Departure]:
    """Write every vehicle's vType, the plan's routes and the departures to ``path``."""
    departures = draw_departures(config, plan)
    lines = ["<routes>\n"]
    lines += [_vtype_xml(v.driver, config) for v in departures]
    lines += [
        f'  <route id="r{i}" edges="{" ".join(r.edges)}"/>\n'
        for i, r in enumerate(plan.routes)
        if not r.trip
    ]
    lines += [_vehicle_xml(v, plan.routes[v.route]) for v in departures]
    lines.append("</routes>\n")
    path.write_text("".join(lines))
    return departures
