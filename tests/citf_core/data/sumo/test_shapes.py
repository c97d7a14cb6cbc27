"""Road shapes of the generator: ramps, lane drops, the signalised arterial, drivers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sumo", reason="eclipse-sumo (extra 'sim') is not installed")
import sumolib

from citf_core.data.sumo.batch import plan_batch
from citf_core.data.sumo.config import SumoScenarioConfig, config_from_dict
from citf_core.data.sumo.demand import draw_departures
from citf_core.data.sumo.network import highway_plan
from citf_core.data.sumo.plan import build_plan
from citf_core.data.sumo.runner import generate_sumo_dataset, road_plan
from citf_core.data.sumo.shapes import HighwayShape, UrbanShape
from citf_core.data.sumo.urban import urban_plan
from citf_core.data.table import read_track_table

RAMPS = HighwayShape(
    lanes=3, length_m=3000.0, on_ramps_m=(600.0,), off_ramps_m=(1500.0,), lane_drops_m=(2200.0,)
)


def test_highway_sections_follow_ramps_and_drops(tmp_path: Path) -> None:
    plan = highway_plan(RAMPS)
    # 0-600: 3, merge 600-900: 4, 900-1300: 3, deceleration 1300-1500: 4, 1500-2200: 3, then 2
    assert [plan.lane_counts()[f"h{k}"] for k in range(6)] == [3, 4, 3, 4, 3, 2]
    net_path, _ = build_plan(plan, tmp_path)
    net = sumolib.net.readNet(str(net_path))
    assert {e.getID(): e.getLaneNumber() for e in net.getEdges()} == plan.lane_counts()
    on, off = net.getEdge("on0"), net.getEdge("off0")
    assert [e.getID() for e in on.getOutgoing()] == ["h1"]
    assert "off0" in {e.getID() for e in net.getEdge("h3").getOutgoing()}
    # lane drop: h4's rightmost lane (index 0) has no successor; its others do
    h4 = net.getEdge("h4")
    assert not h4.getLane(0).getOutgoing() and all(h4.getLane(i).getOutgoing() for i in (1, 2))
    assert off.getLaneNumber() == 1 and plan.lane_ids is not None
    assert plan.lane_ids["on0_0"] == 4 and plan.lane_ids["off0_0"] == 4  # the lane it joins


def test_every_route_is_a_connected_path() -> None:
    plan = highway_plan(RAMPS)
    edges = {e.edge_id: e for e in plan.edges}
    for route in plan.routes:
        pairs = zip(route.edges, route.edges[1:], strict=False)
        assert all(edges[a].to_node == edges[b].from_node for a, b in pairs)
    assert {r.edges[-1] for r in plan.routes} == {"h5", "off0"}
    for origin in ("h0", "on0"):  # each entry's route weights are a distribution
        assert sum(r.weight for r in plan.routes if r.origin == origin) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "bad",
    [
        {"lanes": 2, "lane_drops_m": (1000.0, 2000.0)},
        {"on_ramps_m": (1000.0, 1350.0)},
        {"off_ramps_m": (50.0,)},
        {"exit_share": 1.5},
    ],
)
def test_impossible_highway_shapes_are_refused(bad: dict) -> None:
    with pytest.raises(ValueError):
        HighwayShape(**{"lane_drops_m": (), **bad})


@pytest.fixture(scope="module")
def urban_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("urban") / "run"
    shape = UrbanShape(intersections=2, spacing_m=200.0, cycle_s=60)
    generate_sumo_dataset(
        SumoScenarioConfig(
            minutes=3.0, seed=5, scenario="urban", flow_veh_per_h=700.0, urban=shape
        ),
        out,
    )
    return out


def test_urban_net_has_signals_and_turning_pockets(urban_run: Path) -> None:
    net = sumolib.net.readNet(str(urban_run / "sumo" / "urban.net.xml"), withPrograms=True)
    assert sorted(tls.getID() for tls in net.getTrafficLights()) == ["i0", "i1"]
    programs = net.getTLS("i0").getPrograms()
    states = {p.state for prog in programs.values() for p in prog.getPhases()}
    assert any("r" in s for s in states) and any("G" in s for s in states)
    for k in range(2):  # a pocket lane more than the link before it
        assert net.getEdge(f"eb_pocket{k}").getLaneNumber() == 3
        assert net.getEdge(f"eb_link{k}").getLaneNumber() == 2


def test_urban_vehicles_stop_and_queue_at_red(urban_run: Path) -> None:
    df = read_track_table(urban_run / "tracks.parquet")
    assert df["recording"].iloc[0] == "sumo_urban"
    speed = np.hypot(df["vx"], df["vy"])
    eastbound = (np.cos(df["heading"]) > 0.9) & (df["y"] < 0) & (df["y"] > -10)
    # stopped eastbound vehicles stand just upstream of a crossing (x = 200, 400)
    stopped = df.loc[eastbound & (speed < 0.1), "x"].to_numpy()
    gap = np.min(np.abs(stopped[:, None] - np.array([200.0, 400.0])[None, :] + 40), axis=1)
    assert len(stopped) > 100 and np.median(gap) < 60
    # a queue: several vehicles standing at one instant
    queue = df.loc[eastbound & (speed < 0.1)].groupby("t").size()
    assert queue.max() >= 3
    assert set(df.loc[speed > 5, "vehicle_id"]) & set(df.loc[speed < 0.1, "vehicle_id"])


def test_driver_parameters_differ_per_vehicle() -> None:
    config = SumoScenarioConfig(minutes=5, seed=2)
    departures = draw_departures(config, road_plan(config))
    normal = [d.driver for d in departures if d.driver.name.startswith("car_normal@")]
    tau = next(d for d in config.driver_types if d.name == "car_normal").tau_s
    taus = np.array([d.tau_s for d in normal])
    assert len(normal) > 50 and len(set(taus)) > len(normal) // 2
    assert np.mean(taus) == pytest.approx(tau, rel=0.05)  # around the type's value
    assert np.all((taus >= tau * 0.7 - 1e-3) & (taus <= tau * 1.3 + 1e-3))  # clipped at 2 std
    assert len({d.accel_mps2 for d in normal}) > len(normal) // 2
    assert len({d.driver.name for d in departures}) == len(departures)


def test_config_json_round_trip_and_unknown_fields() -> None:
    from dataclasses import asdict

    config = plan_batch(0.25, 0.25, 15, seed=3)[0].config
    assert config_from_dict(json.loads(json.dumps(asdict(config)))) == config
    with pytest.raises(ValueError, match="unknown field"):
        config_from_dict({"minutes": 1, "seed": 1, "highway": {"lanez": 3}})


def test_batch_plan_varies_shapes_and_covers_the_hours() -> None:
    chunks = plan_batch(4.0, 2.0, 15.0, seed=0)
    highway = [c.config for c in chunks if c.config.scenario == "highway"]
    urban = [c.config for c in chunks if c.config.scenario == "urban"]
    assert sum(c.minutes for c in highway) >= 240 and sum(c.minutes for c in urban) >= 120
    assert (
        len({(c.highway.lanes, c.highway.on_ramps_m, c.highway.off_ramps_m) for c in highway}) > 4
    )
    assert len({c.urban.intersections for c in urban}) > 1
    assert len({c.recording_name for c in highway + urban}) == len(chunks)
    for c in highway[:4]:
        highway_plan(c.highway)  # every layout is buildable as a plan
    for c in urban[:2]:
        urban_plan(c.urban)


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "citf_cli.main", "data", *args], capture_output=True, text=True
    )


def test_a_configuration_sumo_refuses_is_one_line_exit_2_and_leaves_nothing(tmp_path: Path) -> None:
    config = tmp_path / "bad.json"
    config.write_text(json.dumps({"minutes": 0.5, "seed": 1, "car_follow_model": "NoSuchModel"}))
    out = tmp_path / "out"
    done = run_cli("sumo", "--config", str(config), "--out", str(out), "--no-progress")
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "NoSuchModel" in done.stderr
    assert not out.exists()


def test_a_bad_config_file_is_one_line_exit_2(tmp_path: Path) -> None:
    config = tmp_path / "bad.json"
    config.write_text(json.dumps({"minutes": 1, "seed": 1, "scenario": "rural"}))
    done = run_cli("sumo", "--config", str(config), "--out", str(tmp_path / "o"))
    assert done.returncode == 2 and "scenario must be one of" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_batch_skips_finished_chunks_and_reruns_changed_ones(tmp_path: Path) -> None:
    from dataclasses import asdict, replace

    from citf_core.data.sumo.batch import is_done, run_batch

    chunk = plan_batch(0.25, 0.0, 15.0, seed=1)[0]
    folder = tmp_path / chunk.name
    folder.mkdir()
    (folder / "tracks.parquet").write_bytes(b"")
    (folder / "config.json").write_text(json.dumps({"config": asdict(chunk.config)}))
    assert is_done(chunk, tmp_path)
    assert run_batch([chunk], tmp_path, jobs=1, report=lambda _: None) == {}  # nothing to run
    changed = replace(chunk, config=replace(chunk.config, flow_veh_per_h=1000.0))
    assert not is_done(changed, tmp_path)
    (folder / "tracks.parquet").unlink()
    assert not is_done(chunk, tmp_path)  # a run that stopped before its table
