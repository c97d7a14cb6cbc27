"""Session buffer: offline parity, atomic rejection, gaps, derived kinematics, memory."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig, grid_recording, make_samples
from service.session import (
    InputError,
    Observation,
    Session,
    SessionConfig,
    Snapshot,
    StaleTimestampError,
    TooLargeError,
    target_inputs,
)
from service.session.track import VehicleTrack
from tests.service.session.scenes import highway, without

CONFIG = SessionConfig(SamplerConfig(), FeatureConfig(), max_gap_s=1.0, max_vehicles=10)
FIELDS = ("kinematics", "safety", "behaviour", "agent_mask", "history_mask", "heading_rad")


def replay(snaps: list[Snapshot], session: Session | None = None) -> Session:
    session = session or Session(CONFIG)
    for snap in snaps:
        session.apply(snap)
    return session


def offline_inputs(
    snaps: list[Snapshot], short_history_steps: int | None = None, config: SessionConfig = CONFIG
) -> dict[tuple[int, int], tuple[object, int]]:
    rows = [(s.timestamp_s, o) for s in snaps for o in s.vehicles]
    rec = grid_recording(
        "synthetic",
        np.array([t for t, _ in rows]),
        np.array([o.vehicle_id for _, o in rows], dtype=np.int64),
        np.array([[o.x_m, o.y_m, o.vx_mps, o.vy_mps, o.ax_mps2, o.ay_mps2] for _, o in rows]),
        np.array([o.heading_rad for _, o in rows]),
        np.full(len(rows), np.nan),
        config.sampler.dt_s,
    )
    out = {}
    samples = make_samples(
        rec, config.sampler, config.features, stride=1, short_history_steps=short_history_steps
    )
    for s in samples:
        for i, (v, t) in enumerate(zip(s.vehicle_id, s.t_s, strict=True)):
            out[(int(v), round(t / config.sampler.dt_s))] = (s.inputs, i)
    return out


def same_as_offline(got, offline: dict[tuple[int, int], tuple[object, int]]) -> list[int]:
    """Rows of ``got`` (TargetInputs on the grid) the offline windows hold, each checked
    equal to its window bit for bit."""
    rows = []
    for i, vid in enumerate(got.ids):
        if (vid, got.tick) in offline and got.offset_s < 1e-9:
            ref, j = offline[(vid, got.tick)]
            for name in FIELDS:
                np.testing.assert_array_equal(
                    getattr(got.inputs, name)[i], getattr(ref, name)[j], err_msg=name
                )
            rows.append(i)
    return rows


# 3 of 5 neighbours, chosen by plain distance, reaching further ahead, or lanes first too
NEAREST_3 = replace(CONFIG, sampler=SamplerConfig(max_neighbors=3))
AHEAD_3 = replace(CONFIG, sampler=SamplerConfig(max_neighbors=3, neighbor_ahead_scale=3.0))
LANES_3 = replace(
    CONFIG,
    sampler=SamplerConfig(max_neighbors=3, neighbor_ahead_scale=3.0, neighbor_lateral_scale=2.0),
)


@pytest.mark.parametrize(
    "config", [CONFIG, NEAREST_3, AHEAD_3, LANES_3], ids=["all", "nearest", "ahead", "lanes"]
)
def test_inputs_equal_the_offline_sample_maker_bit_for_bit(config: SessionConfig) -> None:
    snaps = highway(n_vehicles=6)
    offline = offline_inputs(snaps, config=config)
    session, compared = Session(config), 0
    for snap in snaps:
        session.apply(snap)
        compared += len(same_as_offline(target_inputs(session, snap, None), offline))
    assert compared >= 6 * 8


def test_the_ahead_scale_changes_which_neighbours_a_target_gets() -> None:
    snap = highway(n_vehicles=6)[-1]
    got = [
        target_inputs(replay(highway(n_vehicles=6), Session(c)), snap, None).inputs
        for c in (NEAREST_3, AHEAD_3)
    ]
    ahead = [(g.kinematics[:, 1:, -1, 0] > 0).sum() for g in got]
    assert ahead[1] > ahead[0]


def test_a_model_of_young_tracks_gets_them_as_the_sample_maker_cuts_them() -> None:
    snaps = highway()
    offline = offline_inputs(snaps) | offline_inputs(snaps, short_history_steps=6)
    session, young = Session(replace(CONFIG, min_history_steps=6)), 0
    for snap in snaps:
        session.apply(snap)
        got = target_inputs(session, snap, None)
        if got.inputs is None:
            continue
        seen = got.inputs.history_mask[:, 0].sum(axis=1)
        assert (seen >= 6).all()
        for vid in got.pending:  # every vehicle of the snapshot is a target or pending
            track = session.tracks.get(vid)
            assert track is None or sum(track.has(got.tick - j) for j in range(6)) < 6
        young += int((seen[same_as_offline(got, offline)] < 16).sum())
    assert young >= 8


def state(session: Session) -> tuple[object, ...]:
    tracks = {
        vid: (tr.tick.copy(), tr.values.copy(), tr.features.copy(), tr.last_t_s)
        for vid, tr in session.tracks.items()
    }
    return session.last_t_s, session.tick, repr(tracks), repr(vars(session.features._slots))


@pytest.mark.parametrize(
    ("bad", "error", "field"),
    [
        (
            lambda s: dataclasses.replace(s, timestamp_s=s.timestamp_s - 0.1),
            StaleTimestampError,
            "timestamp",
        ),
        (
            lambda s: Snapshot(s.timestamp_s + 0.1, (*s.vehicles, s.vehicles[0])),
            InputError,
            "vehicles[4].id",
        ),
        (
            lambda s: Snapshot(
                s.timestamp_s + 0.1,
                (*s.vehicles, dataclasses.replace(s.vehicles[1], vehicle_id=99)),
            ),
            InputError,
            "vehicles[4].x",
        ),
        (
            lambda s: Snapshot(
                s.timestamp_s + 0.1, (*s.vehicles, Observation(7, 1.0, float("nan")))
            ),
            InputError,
            "vehicles[4].y",
        ),
        (
            lambda s: Snapshot(s.timestamp_s + 0.1, (Observation(7, 1.0, 2.0, vx_mps=1.0),)),
            InputError,
            "vehicles[0].vy",
        ),
        (
            lambda s: Snapshot(
                s.timestamp_s + 0.1, tuple(Observation(i, i, 0.0) for i in range(11))
            ),
            TooLargeError,
            "vehicles",
        ),
        (  # no velocity sent, and a position 1 m on a microsecond later: 1e6 m/s derived
            lambda s: Snapshot(
                s.timestamp_s + 1e-6,
                (Observation(0, s.vehicles[0].x_m + 1.0, s.vehicles[0].y_m), *s.vehicles[1:]),
            ),
            InputError,
            "vehicles[0].x",
        ),
        (  # a velocity 900 m/s on and no acceleration sent: a derived 9,000 m/s^2
            lambda s: Snapshot(
                s.timestamp_s + 0.1,
                (
                    *s.vehicles[:3],
                    dataclasses.replace(s.vehicles[3], vx_mps=900.0, ax_mps2=None, ay_mps2=None),
                ),
            ),
            InputError,
            "vehicles[3].vx",
        ),
    ],
)
def test_a_rejected_snapshot_leaves_the_session_unchanged(bad, error, field) -> None:
    snaps = highway(seconds=4.0)
    session = replay(snaps[:-1])
    before = state(session)
    with pytest.raises(error) as info:
        session.apply(bad(snaps[-2]))
    assert info.value.field == field
    assert state(session) == before
    session.apply(snaps[-1])
    fresh = replay(snaps)
    a, b = target_inputs(session, snaps[-1], None), target_inputs(fresh, snaps[-1], None)
    assert a.ids == b.ids and a.ids
    np.testing.assert_array_equal(a.inputs.safety, b.inputs.safety)


def test_short_gap_is_interpolated_and_flagged_long_gap_restarts() -> None:
    snaps = highway(seconds=6.0)
    gap = [without(s, 2) if 30 <= i < 34 else s for i, s in enumerate(snaps)]
    session = replay(gap[:40])
    got = target_inputs(session, gap[39], None)
    flags = dict(zip(got.ids, got.interpolated.tolist(), strict=True))
    assert flags[2] is True and flags[0] is False
    assert session.tracks[2].window(session.tick)[2].all()
    long_gap = [without(s, 2) if 30 <= i < 42 else s for i, s in enumerate(snaps)]
    session = replay(long_gap[:44])
    assert 2 in target_inputs(session, long_gap[43], None).pending


def test_velocity_and_acceleration_are_derived_when_absent() -> None:
    snaps = [
        Snapshot(t, (Observation(1, 10.0 + 5.0 * t + t * t, 0.0), Observation(2, 0.0, 3.0)))
        for t in (0.0, 0.1, 0.2, 0.3)
    ]
    session = replay(snaps)
    last = session.tracks[1].last_values
    assert last[2] == pytest.approx((10.0 + 1.5 + 0.09 - (10.0 + 1.0 + 0.04)) / 0.1)
    assert last[4] == pytest.approx(2.0)
    assert session.tracks[2].last_values[2:6].tolist() == [0.0, 0.0, 0.0, 0.0]


def test_positions_a_subnormal_time_apart_are_refused_not_an_infinite_speed() -> None:
    session = replay([Snapshot(0.0, (Observation(1, 0.0, 0.0), Observation(2, 10.0, 0.0)))])
    before = state(session)
    later = Snapshot(5e-324, (Observation(1, 1.0, 0.0), Observation(2, 10.0, 0.0)))
    with pytest.raises(InputError, match="beyond 1000 m/s") as info:
        session.apply(later)  # accepted before, and then every snapshot failed at its tick
    assert info.value.field == "vehicles[0].x"
    assert state(session) == before


def test_heading_unwrapping_matches_numpy_over_the_track() -> None:
    raw = np.angle(np.exp(1j * np.linspace(2.5, 9.0, 40)))
    track, got = VehicleTrack(16), []
    for i, h in enumerate(raw):
        unwrapped, corr = track.unwrap_heading(float(h))
        track.commit_observation(0.1 * i, np.zeros(7), float(h), corr, True)
        got.append(unwrapped)
    np.testing.assert_array_equal(np.array(got), np.unwrap(raw))


def test_vehicles_that_left_are_dropped_after_the_window() -> None:
    snaps = highway(seconds=8.0)
    left = [without(s, 3) if i > 20 else s for i, s in enumerate(snaps)]
    session = replay(left)
    assert 3 not in session.tracks
    assert 3 not in session.features.tracked_ids
    assert set(session.tracks) == {0, 1, 2}


@pytest.mark.parametrize("hz", [10.0, 7.0, 25.0])
def test_the_key_a_step_promises_is_the_key_after_its_commit(hz: float) -> None:
    """The predictor decides on the promised key whether a full queue refuses a snapshot,
    and looks the kept pass up by the committed one: they must agree, vehicles leaving
    and joining included."""
    snaps = highway(n_vehicles=4, seconds=4.0, hz=hz)
    snaps = [*snaps[:10], *(without(s, 1) for s in snaps[10:25]), *snaps[25:]]
    session = Session(CONFIG)
    seen = set()
    for snap in snaps:
        step = session.plan(snap)
        promised = session.reuse_key([0, 1], step)
        session.commit(step)
        assert session.reuse_key([0, 1]) == promised
        seen.add(step.changes_grid)
    assert seen == {True, False}  # both kinds of snapshot were seen


def test_a_track_copy_shares_no_state_with_its_original() -> None:
    track = VehicleTrack(CONFIG.sampler.history_steps)
    track.write(3, np.arange(7.0), np.ones(23), interpolated=True)
    track.commit_observation(0.6, np.arange(7.0), 0.1, 0.0, True)
    twin = track.copy()
    twin.write(4, -np.arange(7.0), np.zeros(23), interpolated=False)
    twin.commit_observation(0.8, -np.arange(7.0), 0.2, 0.0, True)
    twin.last_values[0] = 99.0
    assert not track.has(4) and track.last_tick == 3 and track.last_t_s == 0.6
    assert track.last_values.tolist() == list(np.arange(7.0)) and track.interpolated[3]
    assert twin.has(3) and twin.has(4) and twin.last_tick == 4
