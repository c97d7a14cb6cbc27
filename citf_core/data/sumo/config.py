"""The configuration of one SUMO scenario: road shape, demand, driver types, noise, seed."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from citf_core.data.sumo.shapes import HighwayShape, UrbanShape

SCENARIOS = ("highway", "urban")


@dataclass(frozen=True)
class DriverType:
    """One class of drivers (Krauss car following, SL2015 sublane lane changing).

    ``fraction`` is its share of the demand; the other fields are SUMO vType attributes
    in SUMO's units (m, m/s², s); ``speed_factor`` is a SUMO distribution string. Every
    vehicle gets its own vType: accel, decel, tau, sigma, min gap and the three lane-change
    parameters are this class's values times a factor drawn per vehicle and parameter
    from a normal of mean 1 and std ``variation``, clipped to ±2 std (sigma also to 1).
    """

    name: str
    fraction: float
    vclass: str
    length_m: float
    width_m: float
    accel_mps2: float
    decel_mps2: float
    tau_s: float
    sigma: float
    speed_factor: str
    lc_assertive: float
    lc_cooperative: float
    lc_speed_gain: float
    max_speed_mps: float = 50.0
    min_gap_m: float = 2.5
    variation: float = 0.15

    def __post_init__(self) -> None:
        numbers = (self.length_m, self.width_m, self.accel_mps2, self.decel_mps2, self.tau_s,
                   self.min_gap_m)  # fmt: skip
        if not all(math.isfinite(v) and v > 0 for v in numbers):
            raise ValueError(f"driver type {self.name}: sizes, accel, decel, tau must be > 0")
        if not 0 <= self.sigma <= 1 or not 0 < self.fraction <= 1:
            raise ValueError(f"driver type {self.name}: sigma in [0, 1], fraction in (0, 1]")
        if not 0 <= self.variation < 0.5:  # a factor 1 - 2 * 0.5 = 0 would break SUMO
            raise ValueError(f"driver type {self.name}: variation in [0, 0.5)")


# Why these values: aggressive drivers keep short gaps and change lanes for small gains,
# cautious ones the opposite; trucks are long, slow to accelerate and capped at 90 km/h.
# The spread in tau and speedFactor is what lets a lane drop break down into stop-and-go.
# Gaps (tau, minGap) and the lane-change eagerness are tuned toward the time headways and
# lane-change rate measured on US-101 (docs/data.md, "Real vs simulated").
DEFAULT_DRIVER_TYPES = (
    DriverType("car_aggressive", 0.20, "passenger", 4.5, 1.8, 3.5, 5.0, 0.6, 0.3,
               "normc(1.15,0.08,0.9,1.4)", 2.0, 0.3, 4.0, min_gap_m=2.0),
    DriverType("car_normal", 0.45, "passenger", 4.7, 1.8, 3.0, 4.5, 1.0, 0.5,
               "normc(1.0,0.08,0.8,1.2)", 1.2, 1.0, 2.0, min_gap_m=2.0),
    DriverType("car_cautious", 0.20, "passenger", 4.7, 1.8, 2.2, 3.5, 1.4, 0.6,
               "normc(0.9,0.06,0.75,1.1)", 0.8, 1.0, 1.0, min_gap_m=2.5),
    DriverType("truck", 0.15, "truck", 12.0, 2.5, 1.0, 3.0, 1.4, 0.4,
               "normc(1.0,0.05,0.9,1.1)", 0.8, 1.0, 0.6, 25.0, min_gap_m=2.5),
)  # fmt: skip


@dataclass(frozen=True)
class SumoScenarioConfig:
    """Everything that determines a generated data set; written beside it as JSON.

    ``scenario`` picks the road: ``highway`` (shape ``highway``; ``flow_veh_per_h``
    enters the main road, ``ramp_flow_veh_per_h`` every on-ramp) or ``urban`` (shape
    ``urban``; ``flow_veh_per_h`` enters each end of the arterial, the cross streets carry
    the shape's ``cross_flow_veh_per_h``). ``recording`` names the table's recording
    (default ``sumo_<scenario>``).
    """

    minutes: float
    seed: int
    scenario: str = "highway"
    flow_veh_per_h: float = 4800.0
    ramp_flow_veh_per_h: float = 900.0
    noise_m: float = 0.0
    step_s: float = 0.1
    lateral_resolution_m: float = 0.8
    max_lateral_speed_mps: float = 1.5
    car_follow_model: str = "Krauss"
    recording: str = ""
    highway: HighwayShape = field(default_factory=HighwayShape)
    urban: UrbanShape = field(default_factory=UrbanShape)
    driver_types: tuple[DriverType, ...] = field(default=DEFAULT_DRIVER_TYPES)

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ValueError(
                f"scenario must be one of {', '.join(SCENARIOS)}, got {self.scenario!r}"
            )
        for name in ("minutes", "flow_veh_per_h", "ramp_flow_veh_per_h", "noise_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be a finite number, got {getattr(self, name)}")
        if not 0 <= self.seed < 2**31:  # SUMO's --seed and numpy's generators take it
            raise ValueError(f"seed must be in 0..2^31-1, got {self.seed}")
        if not self.minutes > 0:
            raise ValueError(f"minutes must be positive, got {self.minutes}")
        if self.flow_veh_per_h < 0 or self.ramp_flow_veh_per_h < 0:
            raise ValueError("flows must be non-negative")
        if self.flow_veh_per_h + self.ramp_flow_veh_per_h == 0:
            raise ValueError("at least one flow must be positive")
        if self.noise_m < 0:
            raise ValueError(f"noise_m must be non-negative, got {self.noise_m}")
        if not self.step_s > 0 or not self.lateral_resolution_m > 0:
            raise ValueError("step_s and lateral_resolution_m must be positive")
        if not self.driver_types:
            raise ValueError("at least one driver type is needed")
        if any("@" in d.name for d in self.driver_types):  # vType ids are name@number
            raise ValueError("driver type names must not contain '@'")
        total = sum(d.fraction for d in self.driver_types)
        if not math.isclose(total, 1.0, abs_tol=1e-6):
            raise ValueError(f"driver type fractions must sum to 1, got {total}")

    @property
    def recording_name(self) -> str:
        """The recording of the generated table."""
        return self.recording or f"sumo_{self.scenario}"


def config_from_dict(data: dict[str, Any]) -> SumoScenarioConfig:
    """A config from its JSON form (``asdict`` of one, or any subset of its fields).

    Unknown keys are a ``ValueError`` naming them (a typo must not fall back to a default).
    """
    fields = {f.name for f in dataclasses.fields(SumoScenarioConfig)}
    _refuse_unknown(data, fields, "scenario config")
    try:
        return SumoScenarioConfig(**_nested(data))
    except TypeError as exc:  # a missing required field (minutes, seed) or a wrong type
        raise ValueError(f"scenario config: {exc}") from exc


def _nested(data: dict[str, Any]) -> dict[str, Any]:
    kwargs = dict(data)
    shapes: tuple[tuple[str, Any], ...] = (("highway", HighwayShape), ("urban", UrbanShape))
    for key, cls in shapes:
        if key in kwargs:
            _refuse_unknown(kwargs[key], {f.name for f in dataclasses.fields(cls)}, key)
            shape = {k: tuple(v) if isinstance(v, list) else v for k, v in kwargs[key].items()}
            kwargs[key] = cls(**shape)
    if "driver_types" in kwargs:
        names = {f.name for f in dataclasses.fields(DriverType)}
        for d in kwargs["driver_types"]:
            _refuse_unknown(d, names, "driver type")
        kwargs["driver_types"] = tuple(DriverType(**d) for d in kwargs["driver_types"])
    return kwargs


def _refuse_unknown(data: Any, allowed: set[str], what: str) -> None:
    if not isinstance(data, dict):
        raise ValueError(f"{what} must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(f"{what}: unknown field(s) {', '.join(unknown)}")
