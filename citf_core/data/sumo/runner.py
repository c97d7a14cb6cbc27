"""Run one SUMO scenario and write it as a canonical table plus its exact configuration.

``DIR/tracks.parquet`` is the canonical table; ``DIR/config.json`` holds the scenario
configuration, the SUMO version, the exact commands and counts; ``DIR/sumo/`` keeps the
network, the routes and SUMO's log, so the run can be repeated by hand.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from citf_core.data.kinematics import fill_derived_kinematics
from citf_core.data.sources.sumo_fcd import SumoFcdSource, lane_ids_from_net
from citf_core.data.sumo.binaries import sumo_binary, sumo_env, sumo_version
from citf_core.data.sumo.config import SumoScenarioConfig
from citf_core.data.sumo.demand import Departure, write_routes
from citf_core.data.sumo.network import highway_plan
from citf_core.data.sumo.plan import RoadPlan, build_plan
from citf_core.data.sumo.urban import urban_plan
from citf_core.data.writer import TrackTableWriter
from citf_core.io import atomic_path


@dataclass(frozen=True)
class SumoRunResult:
    """Where a run wrote its table and configuration, and what it holds."""

    table_path: Path
    config_path: Path
    rows: int
    vehicles: int
    sumo_wall_s: float


def sumo_command(config: SumoScenarioConfig, net: Path, routes: Path, fcd: Path) -> list[str]:
    """The ``sumo`` command line: 10 Hz sublane simulation writing Parquet FCD."""
    return [
        sumo_binary("sumo"), "--net-file", str(net), "--route-files", str(routes),
        "--begin", "0", "--end", f"{config.minutes * 60.0:g}",
        "--step-length", f"{config.step_s:g}", "--seed", str(config.seed),
        # Sublane model: lane changes move laterally at <= maxSpeedLat, not in one jump.
        "--lateral-resolution", f"{config.lateral_resolution_m:g}",
        "--default.speeddev", "0",  # spread comes from each vType's speedFactor
        "--fcd-output", str(fcd), "--output.format", "parquet",
        "--fcd-output.acceleration", "--precision", "3",
        "--no-step-log", "true", "--duration-log.statistics", "true",
    ]  # fmt: skip


def road_plan(config: SumoScenarioConfig) -> RoadPlan:
    """The network, lanes and routes of the configured scenario."""
    return (
        highway_plan(config.highway) if config.scenario == "highway" else urban_plan(config.urban)
    )


def generate_sumo_dataset(
    config: SumoScenarioConfig, out_dir: Path, progress: Callable[[int], object] | None = None
) -> SumoRunResult:
    """Build the network, draw the demand, run SUMO and write ``out_dir/tracks.parquet``.

    ``progress`` is called with the number of rows written after each chunk. Raises
    ``RuntimeError`` with the tool's error line when netconvert or SUMO refuse the
    scenario; ``out_dir`` is then as before (removed if this call created it).
    """
    out_dir = Path(out_dir)
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        return _generate(config, out_dir, progress)
    except BaseException:
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        raise


def _generate(
    config: SumoScenarioConfig, out_dir: Path, progress: Callable[[int], object] | None
) -> SumoRunResult:
    work = out_dir / "sumo"
    # SUMO's files go to a staging folder that replaces out_dir/sumo only once the run has
    # succeeded: a failed run leaves an earlier dataset's files and config as they were
    with tempfile.TemporaryDirectory(prefix=".sumo-", dir=out_dir) as tmp:
        staged = Path(tmp) / "sumo"
        staged.mkdir()
        plan = road_plan(config)
        net, netconvert_cmd = build_plan(plan, staged)
        lanes = plan.lane_ids if plan.lane_ids is not None else lane_ids_from_net(net)
        routes = staged / f"{plan.name}.rou.xml"
        departures = write_routes(config, plan, routes)
        fcd = Path(tmp) / "fcd.parquet"
        cmd = sumo_command(config, net, routes, fcd)
        start = time.perf_counter()
        with (staged / "sumo.log").open("w") as log:
            done = subprocess.run(cmd, env=sumo_env(), stdout=log, stderr=subprocess.STDOUT)
        sumo_wall_s = time.perf_counter() - start
        if done.returncode != 0:
            raise RuntimeError(f"sumo exited with {done.returncode}: {_error_line(staged)}")
        table = out_dir / "tracks.parquet"
        source, rows = _convert(config, departures, lanes, fcd, table, progress)
        shutil.rmtree(work, ignore_errors=True)
        staged.replace(work)
    commands = [[arg.replace(str(staged), str(work)) for arg in c] for c in (netconvert_cmd, cmd)]
    result = SumoRunResult(
        table, out_dir / "config.json", rows, source.report.tracks, round(sumo_wall_s, 2)
    )
    _write_config(config, result, commands, len(departures), source, lanes)
    return result


def _error_line(staged: Path) -> str:
    """SUMO's last ``Error:`` line (its very last line is a generic "Quitting")."""
    lines = (staged / "sumo.log").read_text(errors="replace").strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("Error")]
    return (errors or lines or ["no output"])[-1]


def _convert(
    config: SumoScenarioConfig,
    departures: list[Departure],
    lanes: dict[str, int],
    fcd: Path,
    table: Path,
    progress: Callable[[int], object] | None,
) -> tuple[SumoFcdSource, int]:
    sizes = {v.driver.name: (v.driver.length_m, v.driver.width_m) for v in departures}
    source = SumoFcdSource(sizes, lanes, recording=config.recording_name)
    rng = np.random.default_rng([config.seed, 1])  # a stream apart from the demand's
    with atomic_path(table) as partial, TrackTableWriter(partial) as writer:
        for chunk in source.iter_tables(fcd):
            # every vehicle has its own vType name@number; the class is the driver type
            chunk["vehicle_class"] = chunk["vehicle_class"].str.split("@").str[0]
            writer.write(add_position_noise(chunk, config.noise_m, config.step_s, rng))
            if progress is not None:
                progress(len(chunk))
    return source, writer.rows


def add_position_noise(
    df: pd.DataFrame, noise_m: float, dt_s: float, rng: np.random.Generator
) -> pd.DataFrame:
    """``df`` with i.i.d. Gaussian noise of std ``noise_m`` on x and y (no copy at 0).

    With noise the kinematics are re-derived from the noisy positions by the shared rule,
    as a real sensor pipeline would, instead of keeping SUMO's exact values.
    """
    if noise_m == 0:
        return df
    noisy = df.copy()
    noisy["x"] = df["x"].to_numpy() + rng.normal(0.0, noise_m, len(df))
    noisy["y"] = df["y"].to_numpy() + rng.normal(0.0, noise_m, len(df))
    return fill_derived_kinematics(noisy, dt_s)


def _write_config(
    config: SumoScenarioConfig,
    result: SumoRunResult,
    commands: list[list[str]],
    n_departures: int,
    source: SumoFcdSource,
    lanes: dict[str, int],
) -> None:
    payload = {
        "config": asdict(config),
        "sumo_version": sumo_version(),
        "commands": commands,
        "recording": config.recording_name,
        "departures": n_departures,
        "rows": result.rows,
        "vehicles": result.vehicles,
        "conversion": asdict(source.report),
        "sumo_wall_s": result.sumo_wall_s,
        "lane_ids": lanes,
    }
    result.config_path.write_text(json.dumps(payload, indent=2, sort_keys=True) + "\n")
