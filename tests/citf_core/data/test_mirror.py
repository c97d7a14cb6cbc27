"""Mirroring the canonical table: lateral axis flipped, lanes renumbered from the left."""

from __future__ import annotations

import numpy as np
import pandas as pd

from citf_core.data.mirror import mirror_table
from citf_core.data.table import COLUMNS, validate_track_table


def _two_roads() -> pd.DataFrame:
    """highD-like: 3 lanes towards +x (heading 0), 2 towards -x (heading pi), one unknown."""
    rows = []
    for vid, (heading, lane, y) in enumerate(
        [(0.0, 1, -1.0), (0.0, 3, -8.0), (np.pi, 1, 5.0), (np.pi, 2, 9.0), (0.0, None, -4.0)]
    ):
        for t in (0.0, 0.1, 0.2):
            vx, vy = 20 * np.cos(heading), 0.3
            rows.append(("r", t, vid, vx * t, y + vy * t, vx, vy, 0.5, -0.2, heading,
                         4.5, 1.8, lane, "car"))  # fmt: skip
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    df["lane_id"] = df["lane_id"].astype("Int64")
    return df


def test_lateral_components_flip_and_longitudinal_ones_stay() -> None:
    df = _two_roads()
    m = mirror_table(df)
    validate_track_table(m)
    for col in ("y", "vy", "ay"):
        np.testing.assert_array_equal(m[col], -df[col])
    for col in ("t", "vehicle_id", "x", "vx", "ax", "length", "width", "vehicle_class"):
        assert m[col].tolist() == df[col].tolist()
    # -pi is outside (-pi, pi]: a vehicle heading -x keeps heading pi
    np.testing.assert_allclose(m["heading"], [0.0] * 6 + [np.pi] * 6 + [0.0] * 3, atol=1e-12)
    assert (m["recording"] == "r").all()  # the sampler names the copy


def test_lanes_are_reversed_per_direction_of_travel() -> None:
    m = mirror_table(_two_roads())
    lanes = m.groupby("vehicle_id")["lane_id"].first()
    # +x road has lanes 1..3: 1 -> 3, 3 -> 1; the -x road has 1..2: 1 -> 2, 2 -> 1
    assert lanes.iloc[:4].tolist() == [3, 1, 2, 1]
    assert pd.isna(lanes.iloc[4])
