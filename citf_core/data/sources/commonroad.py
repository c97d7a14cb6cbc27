"""CommonRoad XML scenarios (e.g. the NGSIM US-101 scenes) to the canonical table.

Conventions (see ``docs/data.md``):

* CommonRoad states are already SI, world frame, with ``position`` the box *centre*;
  ``t = time_step * dt`` (``timeStepSize``, 0.1 s for US-101).
* ``velocity`` and ``acceleration`` are scalars along ``orientation``, so
  ``vx = v cos(theta)``, ``vy = v sin(theta)`` and likewise for ``ax, ay``; where a state
  lacks acceleration it is derived from the positions by the shared rule.
* One obstacle is one track: initial state plus its trajectory. Obstacles with only a
  set-based prediction (the ``S-1`` scenes) have one state and are dropped as too short.
  The planning problem's ego vehicle is not an obstacle and is not in the table.
* ``lane_id`` comes from the lanelet network: a lanelet's lane is its position counted
  from the left through ``adj_left`` neighbours of the same direction (1 = leftmost);
  a lanelet with no same-direction neighbour (an on-ramp) takes the lane of a successor
  or predecessor. Where lanelets overlap (intersections) a track keeps the lanelet it is
  on or one it can drive into (:func:`match_lanelet`). Positions on no lanelet get ``<NA>``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from commonroad.common.file_reader import CommonRoadFileReader
from commonroad.scenario.lanelet import LaneletNetwork

from citf_core.data.kinematics import derive_kinematics, wrap_angle
from citf_core.data.sources.base import TrackSource

# The 2020a files' intersection fields ("successorsRight" ...) are mapped by the reader
# itself; it logs one warning per lanelet and file (hundreds per Lankershim conversion).
logging.getLogger("commonroad.common.reader.file_reader_xml").setLevel(logging.ERROR)


class CommonRoadSource(TrackSource):
    """Adapter for one CommonRoad XML file or a folder of them (one recording per file)."""

    format_name = "commonroad"

    def iter_tables(self, path: Path) -> Iterator[pd.DataFrame]:
        """One canonical table per scenario file under ``path``."""
        path = Path(path)
        files = sorted(path.glob("*.xml")) if path.is_dir() else [path]
        if not files:
            raise ValueError(f"{path}: no CommonRoad .xml files")
        for file in files:
            table = self._convert_file(file)
            if len(table):
                yield table

    def _convert_file(self, file: Path) -> pd.DataFrame:
        try:
            scenario, _ = CommonRoadFileReader(str(file)).open()
        except Exception as exc:  # the reader raises many types on malformed XML
            raise ValueError(f"{file}: not a readable CommonRoad scenario ({exc})") from exc
        lanes = lanelet_lane_indices(scenario.lanelet_network)
        parts = [
            _obstacle_rows(obstacle, float(scenario.dt), str(scenario.scenario_id))
            for obstacle in scenario.dynamic_obstacles
        ]
        if not parts:
            return self.finish(pd.DataFrame(columns=_ROW_COLUMNS))
        df = pd.concat(parts, ignore_index=True)
        self.report.rows_in += len(df)
        df["lane_id"] = _lanes_at(scenario.lanelet_network, lanes, df)
        return self.finish(df)


_ROW_COLUMNS = (
    "recording", "t", "vehicle_id", "x", "y", "vx", "vy", "ax", "ay", "heading",
    "length", "width", "lane_id", "vehicle_class",
)  # fmt: skip


def _obstacle_rows(obstacle: Any, dt_s: float, recording: str) -> pd.DataFrame:
    states = [obstacle.initial_state]
    trajectory = getattr(obstacle.prediction, "trajectory", None)
    if trajectory is not None:
        states += list(trajectory.state_list)
    pos = np.array([s.position for s in states], dtype=np.float64).reshape(-1, 2)
    theta = np.array([s.orientation for s in states], dtype=np.float64)
    speed = np.array([s.velocity for s in states], dtype=np.float64)
    accel = [getattr(s, "acceleration", None) for s in states]
    if all(a is not None for a in accel):
        a = np.asarray(accel, dtype=np.float64)
        ax, ay = a * np.cos(theta), a * np.sin(theta)
    else:
        k = derive_kinematics(pos[:, 0], pos[:, 1], dt_s)
        ax, ay = k.ax_mps2, k.ay_mps2
    shape = obstacle.obstacle_shape
    return pd.DataFrame(
        {
            "recording": recording,
            "t": np.array([s.time_step for s in states], dtype=np.float64) * dt_s,
            "vehicle_id": int(obstacle.obstacle_id),
            "x": pos[:, 0],
            "y": pos[:, 1],
            "vx": speed * np.cos(theta),
            "vy": speed * np.sin(theta),
            "ax": ax,
            "ay": ay,
            "heading": wrap_angle(theta),
            "length": float(shape.length),
            "width": float(shape.width),
            "lane_id": pd.NA,
            "vehicle_class": str(obstacle.obstacle_type.value).lower(),
        }
    )


def lanelet_lane_indices(network: LaneletNetwork) -> dict[int, int]:
    """Lane index (1 = leftmost) of every lanelet id that can be placed in a lane."""
    lanelets = {ll.lanelet_id: ll for ll in network.lanelets}
    lanes: dict[int, int] = {}
    for lid, ll in lanelets.items():
        if not (ll.adj_left_same_direction or ll.adj_right_same_direction):
            continue
        rank, current = 1, ll
        while current.adj_left is not None and current.adj_left_same_direction:
            current = lanelets[current.adj_left]
            rank += 1
            if rank > len(lanelets):
                raise ValueError(f"lanelet {lid}: cycle in left adjacency")
        lanes[lid] = rank
    changed = True
    while changed:  # isolated lanelets inherit along their successor/predecessor chain
        changed = False
        for lid, ll in lanelets.items():
            if lid in lanes:
                continue
            known = [lanes[n] for n in (*ll.successor, *ll.predecessor) if n in lanes]
            if known:
                lanes[lid] = known[0]
                changed = True
    return lanes


def _lanes_at(network: LaneletNetwork, lanes: dict[int, int], df: pd.DataFrame) -> pd.Series:
    points = list(df[["x", "y"]].to_numpy(dtype=np.float64))
    found = network.find_lanelet_by_position(points)
    follows = {
        ll.lanelet_id: {ll.lanelet_id, *ll.successor, *_same_direction_neighbours(ll)}
        for ll in network.lanelets
    }
    values: list[Any] = []
    track = df["vehicle_id"].to_numpy()
    current: int | None = None
    for row, ids in enumerate(found):
        if row == 0 or track[row] != track[row - 1]:
            current = None
        current = match_lanelet([i for i in ids if i in lanes], current, follows)
        values.append(pd.NA if current is None else lanes[current])
    return pd.Series(values, index=df.index, dtype="Int64")


def _same_direction_neighbours(ll: Any) -> list[int]:
    out = []
    if ll.adj_left is not None and ll.adj_left_same_direction:
        out.append(ll.adj_left)
    if ll.adj_right is not None and ll.adj_right_same_direction:
        out.append(ll.adj_right)
    return out


def match_lanelet(
    candidates: list[int], previous: int | None, follows: dict[int, set[int]]
) -> int | None:
    """The lanelet of a track's next position among the lanelets that contain it.

    Lanelets overlap at intersections (every turning and crossing lanelet contains the
    point), so the first found is arbitrary: keep the lanelet the track is on, else take
    one it can drive into (a successor or a same-direction neighbour), else the first.
    previous: the track's lanelet at the row before (None at its start); follows: lanelet
    id -> itself, its successors and same-direction neighbours.
    """
    if not candidates:
        return None
    if previous is not None:
        if previous in candidates:
            return previous
        reachable = [c for c in candidates if c in follows.get(previous, ())]
        if reachable:
            return reachable[0]
    return candidates[0]
