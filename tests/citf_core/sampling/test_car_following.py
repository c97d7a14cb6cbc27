"""Windows of a car-following pair: the follower is the only target, the leader its only
neighbour, every other neighbour slot masked out."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from citf_core.data.sources.i80_carfollowing import I80CarFollowingSource
from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig, make_samples
from citf_core.sampling.maker import SampleSet
from citf_core.sampling.recording import grid_recording_of_table
from tests.citf_core.data.sources.test_i80_carfollowing import pair_rows, write_pairs


def _pair_samples(tmp_path: Path, name: str = "I80CF-47-39_p39") -> list[SampleSet]:
    path = write_pairs(tmp_path / "i80.parquet", [pair_rows(47, 39, np.arange(500, 800))])
    df = I80CarFollowingSource().load(path)
    assert df["recording"].unique().tolist() == ["I80CF-47-39_p39"]
    rec = grid_recording_of_table(name, df, 0.2)
    return list(make_samples(rec, SamplerConfig(), FeatureConfig(), stride=5))


def test_only_the_follower_is_a_target_and_the_leader_its_one_neighbour(tmp_path: Path) -> None:
    sets = _pair_samples(tmp_path)
    assert sets and all(s.vehicle_id.tolist() == [4700] for s in sets)
    for s in sets:
        inp = s.inputs
        assert inp.agent_mask[:, :2].all() and not inp.agent_mask[:, 2:].any()
        assert not inp.history_mask[:, 2:].any()
        assert not inp.kinematics[:, 2:].any() and not inp.safety[:, 2:].any()
        assert not inp.behaviour[:, 2:].any()
        # the leader is 20 m ahead front to front: centres 20 + (4.5 - 4.8) / 2 apart (the
        # follower's lateral sway turns its frame a little)
        np.testing.assert_allclose(inp.kinematics[:, 1, -1, 0], 19.85, atol=0.01)


def test_without_the_pair_name_both_vehicles_are_targets(tmp_path: Path) -> None:
    sets = _pair_samples(tmp_path, name="some-other-recording")
    assert {int(v) for s in sets for v in s.vehicle_id} == {3900, 4700}
