"""Driver types and vehicles of the scenario, drawn from a seeded generator.

Vehicles are written one by one (not as SUMO ``<flow>``), so the demand is fixed by the
seed here and SUMO's own seed only drives its dawdling and lane-change randomness.
Arrivals on each entry are a Poisson process at the given flow.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from citf_core.data.sumo.config import DriverType, SumoScenarioConfig
from citf_core.data.sumo.network import MAIN_ROUTE, RAMP_ROUTE


@dataclass(frozen=True)
class Departure:
    """One vehicle: id, depart time in s, route name and driver type name."""

    vehicle_id: str
    depart_s: float
    route: str
    driver_type: str


def draw_departures(config: SumoScenarioConfig) -> list[Departure]:
    """Poisson departures on the main road and the ramp, sorted by time."""
    rng = np.random.default_rng(config.seed)
    horizon_s = config.minutes * 60.0
    names = [d.name for d in config.driver_types]
    weights = np.array([d.fraction for d in config.driver_types])
    out: list[Departure] = []
    for route, flow in (("main", config.flow_veh_per_h), ("ramp", config.ramp_flow_veh_per_h)):
        if flow <= 0:
            continue
        gaps = rng.exponential(3600.0 / flow, size=int(flow * horizon_s / 3600.0 * 1.5) + 10)
        times = np.cumsum(gaps)
        times = times[times < horizon_s]
        types = rng.choice(len(names), size=len(times), p=weights / weights.sum())
        out += [
            Departure(f"{route}.{i}", round(float(t), 1), route, names[k])
            for i, (t, k) in enumerate(zip(times, types, strict=True))
        ]
    return sorted(out, key=lambda d: (d.depart_s, d.vehicle_id))


def _vtype_xml(d: DriverType) -> str:
    return (
        f'  <vType id="{d.name}" vClass="{d.vclass}" length="{d.length_m}" width="{d.width_m}" '
        f'accel="{d.accel_mps2}" decel="{d.decel_mps2}" tau="{d.tau_s}" sigma="{d.sigma}" '
        f'speedFactor="{d.speed_factor}" maxSpeed="{d.max_speed_mps}" '
        f'lcAssertive="{d.lc_assertive}" lcCooperative="{d.lc_cooperative}" '
        f'lcSpeedGain="{d.lc_speed_gain}"/>\n'
    )


def write_routes(config: SumoScenarioConfig, path: Path) -> int:
    """Write vTypes, the two routes and every departure to ``path``; returns the count."""
    departures = draw_departures(config)
    lines = ["<routes>\n"]
    lines += [_vtype_xml(d) for d in config.driver_types]
    lines.append(f'  <route id="main" edges="{" ".join(MAIN_ROUTE)}"/>\n')
    lines.append(f'  <route id="ramp" edges="{" ".join(RAMP_ROUTE)}"/>\n')
    # departSpeed="max" inserts at the highest safe speed; "desired" forced emergency
    # braking right after insertion in dense traffic.
    lines += [
        f'  <vehicle id="{v.vehicle_id}" type="{v.driver_type}" route="{v.route}" '
        f'depart="{v.depart_s:.1f}" departLane="best" departSpeed="max"/>\n'
        for v in departures
    ]
    lines.append("</routes>\n")
    path.write_text("".join(lines))
    return len(departures)
