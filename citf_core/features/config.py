"""Feature configuration and column names of ``shared/spec/FEATURES.md``."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

# Bump when a definition in FEATURES.md (or its implementation) changes what numbers come out:
# exported models record it and the loader refuses a mismatch.
FEATURE_SCHEMA_VERSION = 1

SAFETY_NAMES = ("ttc", "tet", "tit", "srp", "drv")
CENTRALITY_NAMES = ("degree", "closeness", "eigenvector", "betweenness", "power", "katz")
BEHAVIOUR_NAMES = tuple(f"{kind}_{c}" for kind in ("bmi", "bti", "bci") for c in CENTRALITY_NAMES)
FEATURE_NAMES = SAFETY_NAMES + BEHAVIOUR_NAMES  # 23 values per vehicle per frame
OUTPUT_COLUMNS = ("frame", "vehicle_id", *FEATURE_NAMES)  # the 25 columns of `citf features`


@dataclass(frozen=True)
class FeatureConfig:
    """The tunable constants of the spec (defaults as in FEATURES.md)."""

    graph_radius_m: float = 50.0
    ttc_max_s: float = 10.0
    ttc_star_s: float = 3.0
    window_s: float = 3.0
    eps: float = 1e-9

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if self.ttc_star_s > self.ttc_max_s:
            raise ValueError("ttc_star_s must not exceed ttc_max_s")

    def window_frames(self, dt_s: float) -> int:
        """W: frames m with t_k - window_s <= t_m <= t_k are k-W .. k."""
        if not math.isfinite(dt_s) or dt_s <= 0:
            raise ValueError(f"dt_s must be a positive finite number, got {dt_s!r}")
        return math.floor(self.window_s / dt_s + 1e-9)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able record of the configuration (for manifests)."""
        return {"schema_version": FEATURE_SCHEMA_VERSION, **asdict(self)}

    @classmethod
    def from_record(cls, record: dict[str, Any] | None) -> FeatureConfig:
        """Inverse of :meth:`to_dict`; None or an empty record gives the defaults.
        ValueError for a record of another feature schema version (features computed by
        other code: nothing made with them may pass for this version's)."""
        record = record or {}
        version = record.get("schema_version", FEATURE_SCHEMA_VERSION)
        if version != FEATURE_SCHEMA_VERSION:
            raise ValueError(
                f"feature schema version {version!r}, the running code computes "
                f"{FEATURE_SCHEMA_VERSION}"
            )
        return cls(**{k: v for k, v in record.items() if k != "schema_version"})
