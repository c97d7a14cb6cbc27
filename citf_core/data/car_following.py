r"""The naming contract of car-following recordings: which of their tracks may be targets.

A car-following source (the NGSIM I-80 pairs) records a follower and its leader, nothing
else. The leader's own leader is missing, so a window centred on the leader would show free
flow where it really followed someone: only the follower's tracks may be targets. The
recording's name says which vehicle that is, so the rule travels with the table (whose
columns are fixed) into every sampler that reads it.

Pairs share vehicles (a leader is often the follower of another pair): the name also
carries the pair's platoon (the pairs linked through shared vehicles), so that
``--split-by recording --group-regex '_p(\d+)'`` keeps a vehicle's pairs in one split.
"""

from __future__ import annotations

import re

import numpy as np

RECORDING_PREFIX = "I80CF-"
# A track id is the vehicle's id * TRACK_ID_FACTOR + k, k = 0, 1, ... per gap-free segment.
TRACK_ID_FACTOR = 100
# The pair's name, followed by its platoon and maybe a road-segment or mirror suffix.
_NAME = re.compile(rf"^{re.escape(RECORDING_PREFIX)}(\d+)-(\d+)(?!\d)")


def recording_name(follower_id: int, leader_id: int, platoon: int) -> str:
    """The recording of one pair: ``I80CF-<follower>-<leader>_p<platoon>``."""
    return f"{RECORDING_PREFIX}{follower_id}-{leader_id}_p{platoon}"


def platoons(pairs: list[tuple[int, int]]) -> list[int]:
    """The platoon of each (follower, leader) pair: the smallest vehicle id among all the
    pairs linked to it through shared vehicles (a connected component)."""
    parent: dict[int, int] = {}

    def root(v: int) -> int:
        parent.setdefault(v, v)
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for follower, leader in pairs:
        a, b = root(follower), root(leader)
        parent[max(a, b)] = min(a, b)  # the root stays the component's smallest id
    return [root(follower) for follower, _ in pairs]


def follower_track_ids(recording: str, vehicle_id: np.ndarray) -> np.ndarray | None:
    """The follower's track ids (sorted, unique) among ``vehicle_id`` (any shape).

    None when ``recording`` is not a car-following pair: then every track may be a target.
    """
    match = _NAME.match(recording)
    if match is None:
        return None
    ids = np.unique(np.asarray(vehicle_id, dtype=np.int64))
    return ids[ids // TRACK_ID_FACTOR == int(match.group(1))]
