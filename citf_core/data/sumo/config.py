"""The configuration of one SUMO scenario: demand, driver types, sensor noise, seed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class DriverType:
    """One SUMO vType (Krauss car following, SL2015 sublane lane changing).

    ``fraction`` is its share of the demand; the other fields are SUMO attributes in
    SUMO's units (m, m/s², s); ``speed_factor`` is a SUMO distribution string.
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

    def __post_init__(self) -> None:
        numbers = (self.length_m, self.width_m, self.accel_mps2, self.decel_mps2, self.tau_s)
        if not all(math.isfinite(v) and v > 0 for v in numbers):
            raise ValueError(f"driver type {self.name}: sizes, accel, decel, tau must be > 0")
        if not 0 <= self.sigma <= 1 or not 0 < self.fraction <= 1:
            raise ValueError(f"driver type {self.name}: sigma in [0, 1], fraction in (0, 1]")


# Why these values: aggressive drivers keep short gaps and change lanes for small gains,
# cautious ones the opposite; trucks are long, slow to accelerate and capped at 90 km/h.
# The spread in tau and speedFactor is what lets a lane drop break down into stop-and-go.
DEFAULT_DRIVER_TYPES = (
    DriverType("car_aggressive", 0.20, "passenger", 4.5, 1.8, 3.5, 5.0, 0.8, 0.3,
               "normc(1.15,0.08,0.9,1.4)", 2.0, 0.3, 2.0),
    DriverType("car_normal", 0.45, "passenger", 4.7, 1.8, 2.6, 4.5, 1.2, 0.5,
               "normc(1.0,0.08,0.8,1.2)", 1.0, 1.0, 1.0),
    DriverType("car_cautious", 0.20, "passenger", 4.7, 1.8, 1.8, 3.5, 1.8, 0.6,
               "normc(0.9,0.06,0.75,1.1)", 0.7, 1.0, 0.5),
    DriverType("truck", 0.15, "truck", 12.0, 2.5, 1.0, 3.0, 1.6, 0.4,
               "normc(1.0,0.05,0.9,1.1)", 0.8, 1.0, 0.3, 25.0),
)  # fmt: skip


@dataclass(frozen=True)
class SumoScenarioConfig:
    """Everything that determines a generated data set; written beside it as JSON."""

    minutes: float
    seed: int
    flow_veh_per_h: float = 4800.0
    ramp_flow_veh_per_h: float = 900.0
    noise_m: float = 0.0
    step_s: float = 0.1
    lateral_resolution_m: float = 0.8
    max_lateral_speed_mps: float = 1.0
    driver_types: tuple[DriverType, ...] = field(default=DEFAULT_DRIVER_TYPES)

    def __post_init__(self) -> None:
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
        total = sum(d.fraction for d in self.driver_types)
        if not math.isclose(total, 1.0, abs_tol=1e-6):
            raise ValueError(f"driver type fractions must sum to 1, got {total}")
