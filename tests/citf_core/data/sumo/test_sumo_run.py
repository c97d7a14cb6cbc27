"""A short SUMO run: schema, determinism for a seed, configuration JSON, smooth lane changes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("sumo", reason="eclipse-sumo (extra 'sim') is not installed")

from citf_core.data.stats import table_stats
from citf_core.data.sumo.config import SumoScenarioConfig
from citf_core.data.sumo.demand import draw_departures
from citf_core.data.sumo.runner import generate_sumo_dataset, road_plan
from citf_core.data.table import read_track_table

MINUTES = 1.5


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("sumo")
    config = SumoScenarioConfig(minutes=MINUTES, seed=3)
    generate_sumo_dataset(config, root / "a")
    generate_sumo_dataset(config, root / "b")
    return root / "a", root / "b"


def test_same_seed_gives_identical_tables(two_runs: tuple[Path, Path]) -> None:
    a, b = (read_track_table(d / "tracks.parquet") for d in two_runs)
    assert len(a) > 10_000
    pd.testing.assert_frame_equal(a, b)


def test_table_schema_and_contents(two_runs: tuple[Path, Path]) -> None:
    df = read_track_table(two_runs[0] / "tracks.parquet")  # validates the schema
    stats = table_stats(df)
    assert stats.time_steps_s == (0.1,)
    assert set(df["vehicle_class"]) <= {"car_aggressive", "car_normal", "car_cautious", "truck"}
    assert len(set(df["vehicle_class"])) >= 3
    assert set(df["lane_id"].dropna().unique()) <= {1, 2, 3, 4, 5}
    # lane changes move sideways at most maxSpeedLat per second, not in one jump
    config = SumoScenarioConfig(minutes=MINUTES, seed=3)
    assert stats.lane_changes > 0
    assert stats.p999_lateral_step_m < 1.15 * config.max_lateral_speed_mps * config.step_s
    np.testing.assert_allclose(df.loc[df.vehicle_class == "truck", "length"], 12.0)


def test_config_json_records_the_run(two_runs: tuple[Path, Path]) -> None:
    payload = json.loads((two_runs[0] / "config.json").read_text())
    assert payload["config"]["seed"] == 3 and payload["config"]["minutes"] == MINUTES
    assert payload["sumo_version"].startswith("Eclipse SUMO sumo 1.")
    assert "--seed" in payload["commands"][1] and "3" in payload["commands"][1]
    assert payload["rows"] == len(read_track_table(two_runs[0] / "tracks.parquet"))
    assert (two_runs[0] / "sumo" / "highway.net.xml").exists()


def test_demand_depends_on_the_seed() -> None:
    plan = road_plan(SumoScenarioConfig(minutes=5, seed=1))
    a = draw_departures(SumoScenarioConfig(minutes=5, seed=1), plan)
    b = draw_departures(SumoScenarioConfig(minutes=5, seed=2), plan)
    assert a == draw_departures(SumoScenarioConfig(minutes=5, seed=1), plan)
    assert a != b
    # Poisson arrivals at 4800 + 900 veh/h over 5 minutes: 475 expected
    assert 400 < len(a) < 550


def test_position_noise_has_the_requested_spread() -> None:
    from citf_core.data.sumo.runner import add_position_noise

    clean = straight_track()
    noisy = add_position_noise(clean, 0.3, 0.1, np.random.default_rng(0))
    assert np.std(noisy["x"] - clean["x"]) == pytest.approx(0.3, rel=0.05)
    assert noisy["vx"].sub(clean["vx"]).abs().max() > 0  # kinematics re-derived


def straight_track() -> pd.DataFrame:
    t = np.arange(100) * 0.1
    return pd.DataFrame(
        {"recording": "s", "t": t, "vehicle_id": 0, "x": 25.0 * t, "y": 0.0, "vx": 25.0,
         "vy": 0.0, "ax": 0.0, "ay": 0.0, "heading": 0.0, "length": 4.5, "width": 1.8,
         "lane_id": pd.array([1] * 100, dtype="Int64"), "vehicle_class": "car_normal"}
    )  # fmt: skip


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(ValueError, match="minutes must be positive"):
        SumoScenarioConfig(minutes=0, seed=1)
    with pytest.raises(ValueError, match="noise_m must be non-negative"):
        SumoScenarioConfig(minutes=1, seed=1, noise_m=-1)


def test_a_failed_run_leaves_an_earlier_dataset_as_it_was(
    two_runs: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    import citf_core.data.sumo.runner as runner

    out = two_runs[1]
    files = {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    command = runner.sumo_command
    monkeypatch.setattr(runner, "sumo_command", lambda *a: [*command(*a), "--no-such-option"])
    with pytest.raises(RuntimeError, match="sumo exited with"):
        generate_sumo_dataset(SumoScenarioConfig(minutes=0.2, seed=99), out)
    assert {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()} == files
    recorded = json.loads((out / "config.json").read_text())["commands"]
    assert all(str(out / "sumo") in " ".join(c) for c in recorded)  # the final paths


@pytest.mark.parametrize(
    "bad", [{"seed": -1}, {"seed": 2**40}, {"noise_m": float("nan")},
            {"flow_veh_per_h": float("inf")}, {"minutes": float("inf")}],
)  # fmt: skip
def test_config_refuses_values_sumo_or_numpy_cannot_take(bad: dict) -> None:
    with pytest.raises(ValueError):
        SumoScenarioConfig(**{"minutes": 1.0, "seed": 1, **bad})
