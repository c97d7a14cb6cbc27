"""Configuration of the window sampler shared by the sample maker and the service."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class SamplerConfig:
    """How a scene becomes model inputs: grid, window lengths, neighbours, labels.

    dt_s: the model's time grid (5 Hz). history_steps: H grid points up to and including
    the current time (16 = 3 s). future_steps: F points after it (25 = 5 s).
    max_neighbors: K nearest vehicles within neighbor_radius_m at the current time.
    neighbor_ahead_scale: a vehicle ahead of the target (along its frame's heading) counts
    as this many times nearer, for the K nearest and the radius alike: above 1 the
    neighbours reach further down the target's road, where a slowdown comes from.
    neighbor_lateral_scale: the part of a distance across the target's heading counts this
    many times: above 1 the vehicles of the target's own and next lanes come before those
    of lanes further away.
    heading_min_speed_mps: below this the target frame's heading comes from the last
    displacement (or the given heading) instead of the velocity.
    maneuver_window_s, lateral_threshold_m, turn_threshold_deg, lane_change_min_m: a lateral
    maneuver is a turn (the path's heading changes by at least turn_threshold_deg), a lane
    change (a lane id change with a sideways move of at least lane_change_min_m) or, where
    lanes are unknown, a lateral displacement of at least lateral_threshold_m within
    +-maneuver_window_s.
    brake_ratio, accelerate_ratio: thresholds on v_future / v_history.
    """

    dt_s: float = 0.2
    history_steps: int = 16
    future_steps: int = 25
    max_neighbors: int = 8
    neighbor_radius_m: float = 50.0
    neighbor_ahead_scale: float = 1.0
    neighbor_lateral_scale: float = 1.0
    heading_min_speed_mps: float = 1.0
    maneuver_window_s: float = 4.0
    lateral_threshold_m: float = 1.8
    turn_threshold_deg: float = 45.0
    lane_change_min_m: float = 0.5
    brake_ratio: float = 0.8
    accelerate_ratio: float = 1.25

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if self.history_steps < 3:
            raise ValueError("history_steps must be at least 3 (velocity and acceleration)")
        if self.brake_ratio >= self.accelerate_ratio:
            raise ValueError("brake_ratio must be below accelerate_ratio")

    @property
    def history_s(self) -> float:
        """Time covered by the history, current step included: (H - 1) * dt."""
        return (self.history_steps - 1) * self.dt_s

    def steps_of(self, history_s: float) -> int:
        """Grid points of a history of ``history_s`` seconds, the current one included."""
        return round(history_s / self.dt_s) + 1

    @property
    def maneuver_steps(self) -> int:
        """Grid steps of the +- maneuver window."""
        return round(self.maneuver_window_s / self.dt_s)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able record of the configuration (for manifests)."""
        return asdict(self)

    @classmethod
    def from_record(
        cls, record: dict[str, Any] | None, dt_s: float, history_steps: int, future_steps: int
    ) -> SamplerConfig:
        """A recorded configuration (``to_dict`` output: a manifest's, a training
        summary's), or, for records older than that, the defaults on the model's grid."""
        if record:
            return cls(**record)
        return cls(dt_s=dt_s, history_steps=history_steps, future_steps=future_steps)

    @classmethod
    def for_model(
        cls, record: Any, dt_s: float, history_steps: int, future_steps: int
    ) -> SamplerConfig:
        """:meth:`from_record` for a model on the grid (dt_s, history_steps, future_steps):
        a ValueError naming the problem for a record that is not a valid configuration (not
        an object, unknown fields, bad values) or that cuts windows on another grid."""
        if record and not isinstance(record, dict):
            raise ValueError(f"sampler configuration must be an object, got {record!r}")
        try:
            config = cls.from_record(record, dt_s, history_steps, future_steps)
        except (TypeError, ValueError) as exc:  # unknown fields, values of the wrong type
            raise ValueError(f"sampler configuration is not valid: {exc}") from exc
        grid = (config.dt_s, config.history_steps, config.future_steps)
        if grid != (dt_s, history_steps, future_steps):
            raise ValueError(
                f"sampler configuration (dt_s, history_steps, future_steps) = {grid} is not "
                f"the model's {(dt_s, history_steps, future_steps)}"
            )
        return config
