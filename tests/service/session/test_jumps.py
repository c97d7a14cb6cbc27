"""A position a vehicle's own motion cannot reach restarts that vehicle's track only:
teleports (with and without a sent velocity), id swaps, a reused id; positions within the
bounds (a frame sent again, lateral noise) continue it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig
from service.session import Observation, Session, SessionConfig, Snapshot, target_inputs
from service.session.jump import JUMP_ACROSS_M, JUMP_ALONG_M, jumped
from service.session.track import VehicleTrack
from tests.service.session.scenes import highway, without

CONFIG = SessionConfig(SamplerConfig(), FeatureConfig(), max_gap_s=1.0, max_vehicles=10)
FIELDS = ("kinematics", "safety", "behaviour", "agent_mask", "history_mask", "heading_rad")
JUMP_AT = 36  # snapshot index (10 Hz): t = 3.6 s, a grid tick, every vehicle ready before


def _no_velocity(snaps: list[Snapshot], vid: int) -> list[Snapshot]:
    """The scene with vehicle ``vid`` sending positions only (its velocity is derived)."""

    def strip(o: Observation) -> Observation:
        if o.vehicle_id != vid:
            return o
        return dataclasses.replace(o, vx_mps=None, vy_mps=None, ax_mps2=None, ay_mps2=None)

    return [Snapshot(s.timestamp_s, tuple(strip(o) for o in s.vehicles)) for s in snaps]


def _moved(snapshot: Snapshot, vid: int, dx_m: float, dy_m: float = 0.0) -> Snapshot:
    vehicles = tuple(
        dataclasses.replace(o, x_m=o.x_m + dx_m, y_m=o.y_m + dy_m) if o.vehicle_id == vid else o
        for o in snapshot.vehicles
    )
    return Snapshot(snapshot.timestamp_s, vehicles)


def _replay(snaps: list[Snapshot]) -> tuple[Session, list[list[object]]]:
    session = Session(CONFIG)
    return session, [session.apply(s) for s in snaps]


def _by_id(session: Session, snap: Snapshot) -> dict[object, dict[str, np.ndarray]]:
    got = target_inputs(session, snap, None)
    assert got.inputs is not None
    return {vid: {f: getattr(got.inputs, f)[i] for f in FIELDS} for i, vid in enumerate(got.ids)}


@pytest.mark.parametrize("velocity_sent", [True, False])
def test_a_teleport_restarts_that_vehicle_only(velocity_sent: bool) -> None:
    snaps = highway(seconds=4.0)
    snaps = snaps if velocity_sent else _no_velocity(snaps, 1)
    jump = _moved(snaps[JUMP_AT], 1, 10_000.0)  # 10 km in 0.1 s
    session, restarts = _replay([*snaps[:JUMP_AT], jump])  # a 422 without velocity before
    assert restarts[-1] == [1] and not any(restarts[1:-1])
    answer = target_inputs(session, jump, None)
    assert 1 in answer.pending and answer.ids == [0, 2, 3]
    assert not answer.interpolated.any()
    # The same as vehicle 1 gone and, with a velocity sent, a new vehicle where it jumped to
    # (one without is not on the grid before its second sighting).
    newcomer = [dataclasses.replace(o, vehicle_id=99) for o in jump.vehicles if o.vehicle_id == 1]
    alike = without(jump, 1)
    alike = Snapshot(alike.timestamp_s, alike.vehicles + tuple(newcomer if velocity_sent else ()))
    unjumped, _ = _replay([*snaps[:JUMP_AT], alike])
    got, want = _by_id(session, jump), _by_id(unjumped, alike)
    for vid in (0, 2, 3):
        for field in FIELDS:
            np.testing.assert_array_equal(got[vid][field], want[vid][field])


def test_the_restarted_track_holds_nothing_from_before_the_jump() -> None:
    snaps = highway(seconds=7.0)
    moved = [_moved(s, 1, 10_000.0) if i >= JUMP_AT else s for i, s in enumerate(snaps)]
    session, restarts = _replay(moved)
    assert restarts[JUMP_AT] == [1] and not any(restarts[JUMP_AT + 1 :])
    ready = target_inputs(session, moved[-1], None)
    assert 1 in ready.ids  # 3 s after the jump the vehicle is predicted again
    track = session.tracks[1]
    assert (track.values[:, 0] > 5_000.0).all()  # every step is at its new place


def test_an_id_swap_restarts_both_vehicles_and_no_other() -> None:
    snaps = highway(seconds=4.0)
    swap = {0: 1, 1: 0}  # in neighbouring lanes, 8 m apart
    swapped = Snapshot(
        snaps[JUMP_AT].timestamp_s,
        tuple(
            dataclasses.replace(o, vehicle_id=swap.get(o.vehicle_id, o.vehicle_id))
            for o in snaps[JUMP_AT].vehicles
        ),
    )
    session, restarts = _replay([*snaps[:JUMP_AT], swapped])
    assert sorted(restarts[-1]) == [0, 1]  # type: ignore[type-var]
    answer = target_inputs(session, swapped, None)
    assert answer.ids == [2, 3] and not answer.interpolated.any()
    assert answer.inputs is not None and np.isfinite(answer.inputs.kinematics).all()


def test_a_reused_id_restarts_within_the_gap() -> None:
    snaps = highway(seconds=4.0)
    gone = [without(s, 2) if 26 <= i < 32 else s for i, s in enumerate(snaps)]
    back = _moved(gone[32], 2, 150.0)  # 0.6 s gone, a new vehicle under its id
    session, restarts = _replay([*gone[:32], back])
    assert restarts[-1] == [2]  # interpolated across 150 m before
    assert not session.tracks[2].interpolated.any()
    assert 2 in target_inputs(session, back, None).pending


@pytest.mark.parametrize(
    ("dx_m", "dy_m"),
    [(0.0, 0.0), (-0.9 * JUMP_ALONG_M, 0.0), (0.0, 0.9 * JUMP_ACROSS_M), (1.0, -1.0)],
)
def test_positions_the_motion_can_reach_continue_the_track(dx_m: float, dy_m: float) -> None:
    snaps = highway(seconds=4.0)
    _, restarts = _replay([*snaps[:JUMP_AT], _moved(snaps[JUMP_AT], 1, dx_m, dy_m)])
    assert not any(restarts[1:])


def test_a_frame_sent_again_with_a_new_time_continues_every_track() -> None:
    snaps = highway(seconds=4.0)
    stale = Snapshot(snaps[JUMP_AT].timestamp_s, snaps[JUMP_AT - 1].vehicles)
    _, restarts = _replay([*snaps[:JUMP_AT], stale])
    assert not any(restarts[1:])


@pytest.mark.parametrize(
    ("velocity_known", "x_m", "y_m", "expected"),
    [
        (True, 2.0 + 0.9 * JUMP_ALONG_M, 0.0, False),  # 20 m/s for 0.1 s, then noise
        (True, 2.0 + 1.1 * JUMP_ALONG_M, 0.0, True),
        (True, 2.0, 1.1 * JUMP_ACROSS_M, True),
        (False, 0.5 * (JUMP_ALONG_M + 10.0), 0.0, False),  # speed bound: 100 m/s
        (False, 1.1 * (JUMP_ALONG_M + 10.0), 0.0, True),
    ],
)
def test_the_bounds(velocity_known: bool, x_m: float, y_m: float, expected: bool) -> None:
    track = VehicleTrack(16)
    values = np.array([0.0, 0.0, 20.0, 0.0, 0.0, 0.0, 0.0])
    track.commit_observation(0.0, values, float("nan"), 0.0, velocity_known)
    assert jumped(Observation(1, x_m, y_m), 0.1, track) is expected
