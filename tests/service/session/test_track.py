"""The tracks' ring windows: all tracks at once equal each read step by step."""

from __future__ import annotations

import numpy as np

from service.session.track import GRID_CHANNELS, N_FEATURES, VehicleTrack, windows

H = 16


def _track(rng: np.random.Generator, ticks: list[int]) -> VehicleTrack:
    track = VehicleTrack(H)
    for k in ticks:
        values, feats = rng.normal(size=GRID_CHANNELS), rng.normal(size=N_FEATURES)
        track.write(k, values, feats, interpolated=bool(rng.integers(2)))
    return track


def _reference(track: VehicleTrack, k_now: int) -> tuple[np.ndarray, ...]:
    """The window read one grid step at a time from the ring."""
    values, feats = np.zeros((H, GRID_CHANNELS)), np.zeros((H, N_FEATURES))
    mask, interp = np.zeros(H, bool), np.zeros(H, bool)
    for i, k in enumerate(range(k_now - H + 1, k_now + 1)):
        if track.has(k):
            slot = k % H
            values[i], feats[i] = track.values[slot], track.features[slot]
            mask[i], interp[i] = True, track.interpolated[slot]
    return values, feats, mask, interp


def test_windows_of_many_tracks_equal_each_track_read_step_by_step() -> None:
    rng = np.random.default_rng(0)
    k_now = 40
    tracks = [
        _track(rng, list(range(10, 41))),  # longer than the ring: old steps overwritten
        _track(rng, [30, 31, 35, 36, 40]),  # gaps
        _track(rng, list(range(0, 20))),  # left before the window's end: stale slots
        _track(rng, [40]),  # just arrived
    ]
    got = windows(tracks, k_now)
    for v, track in enumerate(tracks):
        for part, want in zip(got, _reference(track, k_now), strict=True):
            np.testing.assert_array_equal(part[v], want)
        for part, single in zip(got, track.window(k_now), strict=True):
            np.testing.assert_array_equal(part[v], single)
    assert got[2][2].sum() == 0  # the stale ring of the third track is masked out
