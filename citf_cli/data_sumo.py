"""``citf data sumo`` (one scenario) and ``citf data sumo-set`` (many, in parallel)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from citf_cli.errors import FILE_ERRORS, CliError
from citf_cli.progress import Progress
from citf_core.errors import one_line

READ_ERRORS: tuple[type[BaseException], ...] = (*FILE_ERRORS, ValueError)  # bad JSON too

SCENARIOS = ("highway", "urban")
# CLI flag -> SumoScenarioConfig field; a flag given on the command line overrides --config
FLAG_FIELDS = {
    "minutes": "minutes",
    "seed": "seed",
    "scenario": "scenario",
    "flow": "flow_veh_per_h",
    "ramp_flow": "ramp_flow_veh_per_h",
    "noise_m": "noise_m",
}


def add_sumo(sub: Any) -> None:
    """Register ``citf data sumo``."""
    p = sub.add_parser("sumo", help="simulate highway or urban traffic with SUMO into the table")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        help="JSON of SumoScenarioConfig fields (flags given override it)",
    )
    p.add_argument("--scenario", default=None, help="highway (default) or urban")
    p.add_argument("--minutes", type=float, default=None, help="simulated minutes")
    p.add_argument("--seed", type=int, default=None, help="seed of demand and SUMO")
    p.add_argument(
        "--flow",
        type=float,
        default=None,
        help="main-road (highway) or per-direction arterial (urban) demand, veh/h",
    )
    p.add_argument("--ramp-flow", type=float, default=None, help="per on-ramp demand, veh/h")
    p.add_argument("--noise-m", type=float, default=None, help="std of position noise, m")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(handler=_run_sumo)


def _read_config(args: argparse.Namespace) -> Any:
    from citf_core.data.sumo.config import config_from_dict

    data: dict[str, Any] = {}
    if args.config is not None:
        try:
            data = json.loads(args.config.read_text())
        except READ_ERRORS as exc:
            raise CliError(f"--config {args.config}: {one_line(exc)}") from exc
        if not isinstance(data, dict):
            raise CliError(f"--config {args.config}: must hold a JSON object")
    data |= {f: getattr(args, a) for a, f in FLAG_FIELDS.items() if getattr(args, a) is not None}
    for name in ("minutes", "seed"):
        if name not in data:
            raise CliError(f"--{name} is required (or give it in --config)")
    try:
        return config_from_dict(data)
    except ValueError as exc:
        raise CliError(one_line(exc)) from exc


def _run_sumo(args: argparse.Namespace) -> int:
    from citf_core.data.stats import table_stats
    from citf_core.data.sumo.runner import generate_sumo_dataset
    from citf_core.data.table import read_track_table

    config = _read_config(args)
    bar = Progress("rows written", "rows", enabled=not args.no_progress)
    try:
        result = generate_sumo_dataset(config, args.out, progress=bar.update)
    except RuntimeError as exc:
        raise CliError(one_line(exc)) from exc
    finally:
        bar.close()
    print(f"wrote {result.table_path} and {result.config_path}")
    for line in table_stats(read_track_table(result.table_path)).lines():
        print(f"  {line}")
    return 0


def add_sumo_set(sub: Any) -> None:
    """Register ``citf data sumo-set``."""
    p = sub.add_parser(
        "sumo-set", help="many SUMO scenarios (varied shapes, demands, drivers), resumable"
    )
    p.add_argument("--out", type=Path, required=True, help="output folder, one subfolder a chunk")
    p.add_argument("--highway-hours", type=float, default=4.0, help="simulated highway hours")
    p.add_argument("--urban-hours", type=float, default=2.0, help="simulated urban hours")
    p.add_argument("--chunk-minutes", type=float, default=15.0, help="simulated minutes a chunk")
    p.add_argument("--seed", type=int, default=0, help="seed of the plan")
    p.add_argument("--jobs", type=int, default=2, help="chunks run at the same time")
    p.set_defaults(handler=_run_sumo_set)


def _run_sumo_set(args: argparse.Namespace) -> int:
    from citf_core.data.sumo.batch import plan_batch, run_batch

    if not 1 <= args.jobs <= 64:
        raise CliError(f"--jobs must be 1..64, got {args.jobs}")
    try:
        chunks = plan_batch(args.highway_hours, args.urban_hours, args.chunk_minutes, args.seed)
    except ValueError as exc:
        raise CliError(one_line(exc)) from exc
    start = time.perf_counter()
    try:
        walls = run_batch(chunks, args.out, jobs=args.jobs)
    except RuntimeError as exc:
        raise CliError(f"a chunk failed (rerun to resume): {one_line(exc)}") from exc
    total = time.perf_counter() - start
    print(f"ran {len(walls)} chunks in {total:.0f} s wall ({sum(walls.values()):.0f} s summed)")
    return 0
