"""Many SUMO scenarios over varied road shapes, demands and driver mixes, run in parallel.

``plan_batch`` draws one ``SumoScenarioConfig`` per chunk from a seeded generator (the
ranges are the constants below); ``run_batch`` runs the chunks ``jobs`` at a time, each
into ``OUT/<name>/`` by ``generate_sumo_dataset``, and skips a chunk whose
``config.json`` already records exactly its configuration, so an interrupted batch
resumes where it stopped. Every chunk has its own recording name, so their tables can be
read together.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from citf_core.data.sumo.config import DEFAULT_DRIVER_TYPES, SumoScenarioConfig
from citf_core.data.sumo.runner import generate_sumo_dataset
from citf_core.data.sumo.shapes import HighwayShape, UrbanShape

# Highway layouts as (kind, position / length): every one has at least one bottleneck.
HIGHWAY_LAYOUTS = (
    (("on", 0.3), ("drop", 0.7)),
    (("on", 0.25), ("off", 0.55), ("on", 0.75)),
    (("off", 0.35), ("on", 0.5), ("drop", 0.8)),
    (("on", 0.2), ("on", 0.5), ("drop", 0.8)),
)
HIGHWAY_LANES = (3, 4, 5)
HIGHWAY_LENGTH_M = (2500.0, 3500.0)
# main-road demand per lane of the narrowest section, veh/h: below to above its capacity
HIGHWAY_FLOW_PER_LANE = (1800.0, 2600.0)
RAMP_FLOW = (400.0, 1200.0)
# share of passing vehicles leaving at each off-ramp: with the ramps, the mandatory (weaving)
# lane changes that US-101 has many of
EXIT_SHARE = (0.1, 0.35)
HIGHWAY_SPEED_LIMIT_MPS = (26.8, 29.1)  # 60-65 mph, as on US-101
URBAN_INTERSECTIONS = (2, 4)
URBAN_SPACING_M = (150.0, 300.0)
URBAN_LANES = (2, 3)
URBAN_CYCLE_S = (70, 120)
URBAN_FLOW = (1200.0, 2000.0)  # per arterial direction, veh/h: queues at most reds
URBAN_CROSS_FLOW = (200.0, 500.0)
URBAN_TURN_SHARE = (0.1, 0.3)
MIX_CONCENTRATION = 20.0  # Dirichlet around the default driver mix


@dataclass(frozen=True)
class Chunk:
    """One scenario of a batch: its folder name and configuration."""

    name: str
    config: SumoScenarioConfig


def _mix(rng: np.random.Generator) -> tuple:
    base = np.array([d.fraction for d in DEFAULT_DRIVER_TYPES])
    shares = np.round(rng.dirichlet(base * MIX_CONCENTRATION), 4)
    shares[-1] = 1.0 - shares[:-1].sum()
    shares = np.maximum(shares, 1e-3)
    shares = shares / shares.sum()
    return tuple(
        replace(d, fraction=float(f)) for d, f in zip(DEFAULT_DRIVER_TYPES, shares, strict=True)
    )


def highway_chunk(index: int, seed: int, minutes: float) -> Chunk:
    """Chunk ``index`` of a highway batch: layout, lanes, length, demand and mix drawn."""
    rng = np.random.default_rng([seed, 0, index])
    layout = HIGHWAY_LAYOUTS[index % len(HIGHWAY_LAYOUTS)]
    length = float(np.round(rng.uniform(*HIGHWAY_LENGTH_M), -2))
    events = {
        k: tuple(round(f * length, -1) for kind, f in layout if kind == k)
        for k in ("on", "off", "drop")
    }
    shape = HighwayShape(
        lanes=int(rng.choice(HIGHWAY_LANES)),
        length_m=length,
        on_ramps_m=events["on"],
        off_ramps_m=events["off"],
        lane_drops_m=events["drop"],
        speed_limit_mps=round(float(rng.uniform(*HIGHWAY_SPEED_LIMIT_MPS)), 2),
        exit_share=round(float(rng.uniform(*EXIT_SHARE)), 2),
    )
    narrowest = shape.lanes - len(shape.lane_drops_m)
    flow = round(float(rng.uniform(*HIGHWAY_FLOW_PER_LANE)) * narrowest, -1)
    config = SumoScenarioConfig(
        minutes=minutes,
        seed=int(rng.integers(2**31)),
        scenario="highway",
        flow_veh_per_h=flow,
        ramp_flow_veh_per_h=round(float(rng.uniform(*RAMP_FLOW)), -1),
        recording=f"sumo_highway_{index:03d}",
        highway=shape,
        driver_types=_mix(rng),
    )
    return Chunk(f"highway-{index:03d}", config)


def urban_chunk(index: int, seed: int, minutes: float) -> Chunk:
    """Chunk ``index`` of an urban batch: crossings, lanes, signals, demand and mix drawn."""
    rng = np.random.default_rng([seed, 1, index])
    shape = UrbanShape(
        intersections=int(rng.integers(URBAN_INTERSECTIONS[0], URBAN_INTERSECTIONS[1] + 1)),
        spacing_m=float(np.round(rng.uniform(*URBAN_SPACING_M), -1)),
        lanes=int(rng.integers(URBAN_LANES[0], URBAN_LANES[1] + 1)),
        cycle_s=int(rng.integers(URBAN_CYCLE_S[0], URBAN_CYCLE_S[1] + 1)),
        turn_share=round(float(rng.uniform(*URBAN_TURN_SHARE)), 2),
        cross_flow_veh_per_h=round(float(rng.uniform(*URBAN_CROSS_FLOW)), -1),
    )
    config = SumoScenarioConfig(
        minutes=minutes,
        seed=int(rng.integers(2**31)),
        scenario="urban",
        flow_veh_per_h=round(float(rng.uniform(*URBAN_FLOW)), -1),
        ramp_flow_veh_per_h=0.0,
        recording=f"sumo_urban_{index:03d}",
        urban=shape,
        driver_types=_mix(rng),
    )
    return Chunk(f"urban-{index:03d}", config)


def plan_batch(
    highway_hours: float, urban_hours: float, chunk_minutes: float, seed: int
) -> list[Chunk]:
    """Enough chunks of ``chunk_minutes`` for the requested simulated hours of each kind,
    highway and urban interleaved in the order they run."""
    if not chunk_minutes > 0 or highway_hours < 0 or urban_hours < 0:
        raise ValueError("chunk minutes must be positive and hours non-negative")
    n_highway = int(np.ceil(highway_hours * 60 / chunk_minutes - 1e-9))
    n_urban = int(np.ceil(urban_hours * 60 / chunk_minutes - 1e-9))
    highway = [highway_chunk(i, seed, chunk_minutes) for i in range(n_highway)]
    urban = [urban_chunk(i, seed, chunk_minutes) for i in range(n_urban)]
    # interleaved in proportion, so a batch stopped early holds some of both kinds
    position = [i / n_highway for i in range(n_highway)] + [(i + 0.5) / n_urban for i in
                                                           range(n_urban)]  # fmt: skip
    chunks = highway + urban
    return [chunks[k] for k in np.argsort(position, kind="stable")]


def is_done(chunk: Chunk, out_dir: Path) -> bool:
    """Whether ``out_dir/<name>`` holds a finished run of exactly this configuration."""
    path = out_dir / chunk.name / "config.json"
    if not path.exists() or not (out_dir / chunk.name / "tracks.parquet").exists():
        return False
    recorded = json.loads(path.read_text()).get("config")
    return bool(recorded == json.loads(json.dumps(asdict(chunk.config))))


def _run_one(chunk: Chunk, out_dir: Path, niceness: int) -> tuple[str, float, int]:
    if niceness:
        os.nice(niceness)
    start = time.perf_counter()
    result = generate_sumo_dataset(chunk.config, out_dir / chunk.name)
    return chunk.name, time.perf_counter() - start, result.rows


def run_batch(
    chunks: list[Chunk],
    out_dir: Path,
    jobs: int = 2,
    niceness: int = 10,
    report: Callable[[str], object] = print,
) -> dict[str, float]:
    """Run the unfinished chunks ``jobs`` at a time; returns wall seconds per chunk run.

    ``OUT/plan.json`` lists every chunk's configuration. A failing chunk raises after the
    others in flight have finished (its folder is left as ``generate_sumo_dataset`` leaves
    it); rerunning skips the finished ones.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = {c.name: asdict(c.config) for c in chunks}
    (out_dir / "plan.json").write_text(json.dumps(plan, indent=1, sort_keys=True) + "\n")
    todo = [c for c in chunks if not is_done(c, out_dir)]
    report(f"{len(chunks) - len(todo)} of {len(chunks)} chunks already done")
    walls: dict[str, float] = {}
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_run_one, c, out_dir, niceness) for c in todo]
        for future in as_completed(futures):
            name, wall_s, rows = future.result()
            walls[name] = wall_s
            report(f"{name}: {rows} rows in {wall_s:.0f} s ({len(walls)}/{len(todo)})")
    return walls
