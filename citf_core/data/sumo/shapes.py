"""Road shapes of the SUMO scenarios: a highway with ramps and lane drops, an urban arterial.

Both are plain frozen dataclasses (m, m/s, s, veh/h) that ``network.py`` and ``urban.py``
turn into netconvert input; their checks run before SUMO is started, so a shape that
cannot be built is a ``ValueError`` naming the field.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

MIN_SEPARATION_M = 100.0  # between a ramp's or drop's zone and the next event


@dataclass(frozen=True)
class HighwayShape:
    """A straight one-way highway along +x with ramps and lane drops on the right.

    ``lanes`` at the start; ``on_ramps_m`` are the merge positions (an acceleration lane
    of ``acceleration_lane_m`` follows each), ``off_ramps_m`` the diverge positions (a
    deceleration lane of ``deceleration_lane_m`` precedes each), ``lane_drops_m`` where
    the rightmost lane ends. ``exit_share`` is the share of passing vehicles that take an
    off-ramp; ``ramp_flow_veh_per_h`` of the scenario config enters at every on-ramp.
    """

    lanes: int = 4
    length_m: float = 4000.0
    on_ramps_m: tuple[float, ...] = (1500.0,)
    off_ramps_m: tuple[float, ...] = ()
    lane_drops_m: tuple[float, ...] = (3000.0,)
    acceleration_lane_m: float = 300.0
    deceleration_lane_m: float = 200.0
    speed_limit_mps: float = 33.33
    ramp_speed_mps: float = 22.22
    exit_share: float = 0.15

    def __post_init__(self) -> None:
        if not 1 <= self.lanes <= 8:
            raise ValueError(f"highway lanes must be 1..8, got {self.lanes}")
        if len(self.lane_drops_m) >= self.lanes:
            raise ValueError("highway needs at least one lane left after its lane drops")
        if not 0 <= self.exit_share <= 1:
            raise ValueError(f"exit_share must be in [0, 1], got {self.exit_share}")
        positive = (
            self.length_m,
            self.acceleration_lane_m,
            self.deceleration_lane_m,
            self.speed_limit_mps,
            self.ramp_speed_mps,
        )
        if not all(math.isfinite(v) and v > 0 for v in positive):
            raise ValueError("highway lengths and speeds must be positive")
        zones = sorted(self.zones_m())
        if zones and (zones[0][0] < MIN_SEPARATION_M or zones[-1][1] > self.length_m - 200):
            raise ValueError("highway ramps and lane drops must lie inside the road")
        for (_, end), (start, _) in itertools.pairwise(zones):
            if start - end < MIN_SEPARATION_M:
                raise ValueError(
                    f"highway events closer than {MIN_SEPARATION_M:g} m: {end:g} and {start:g}"
                )

    def zones_m(self) -> list[tuple[float, float]]:
        """``(start, end)`` in m of every ramp's extra lane and every lane drop."""
        return (
            [(x, x + self.acceleration_lane_m) for x in self.on_ramps_m]
            + [(x - self.deceleration_lane_m, x) for x in self.off_ramps_m]
            + [(x, x) for x in self.lane_drops_m]
        )


@dataclass(frozen=True)
class UrbanShape:
    """A two-way arterial along x with ``intersections`` signalised crossings.

    Crossings are ``spacing_m`` apart with cross streets ``cross_street_m`` long each
    side; every arterial approach has a left-turn pocket of ``pocket_m`` in addition to
    its ``lanes``. Signals are SUMO static programs of ``cycle_s`` (netconvert splits the
    phases). ``turn_share`` of arterial vehicles turn at each crossing (half left, half
    right); each cross-street approach carries ``cross_flow_veh_per_h``.
    """

    intersections: int = 3
    spacing_m: float = 250.0
    lanes: int = 2
    cross_lanes: int = 1
    cross_street_m: float = 200.0
    pocket_m: float = 60.0
    speed_limit_mps: float = 15.65  # 35 mph, as on Lankershim Boulevard
    cross_speed_mps: float = 11.18  # 25 mph
    cycle_s: int = 90
    turn_share: float = 0.2
    cross_flow_veh_per_h: float = 250.0

    def __post_init__(self) -> None:
        if not 1 <= self.intersections <= 10:
            raise ValueError(f"urban intersections must be 1..10, got {self.intersections}")
        if not 1 <= self.lanes <= 4 or not 1 <= self.cross_lanes <= 3:
            raise ValueError("urban lanes must be 1..4, cross_lanes 1..3")
        if not 20 <= self.pocket_m <= self.spacing_m / 2 - 20:
            raise ValueError("pocket_m must be at least 20 m and leave 20 m to mid-block")
        if not 30 <= self.cycle_s <= 300:
            raise ValueError(f"cycle_s must be 30..300, got {self.cycle_s}")
        if not 0 <= self.turn_share <= 1 or self.cross_flow_veh_per_h < 0:
            raise ValueError("turn_share must be in [0, 1] and cross_flow_veh_per_h >= 0")
        positive = (self.spacing_m, self.cross_street_m, self.speed_limit_mps, self.cross_speed_mps)
        if not all(math.isfinite(v) and v > 0 for v in positive):
            raise ValueError("urban lengths and speeds must be positive")
