"""``citf replay RECORDING --url URL``: stream a recording to the service as an AV stack would.

Each of ``--sessions`` sessions replays one recording of the file (session i takes
recording i mod R, later ones start ``--offset`` seconds later) as scene snapshots, paced
at ``--speed`` x real time, over HTTP or one WebSocket per session. A session whose
replica was lost (404) resumes with the stateless history form. Prints requests, errors
by status, latency percentiles, the achieved rate and online ADE/FDE of the most likely
path against the recording's own future; ``--json OUT`` writes the same numbers.

A ROS 2 bag or MCAP file of Autoware TrackedObjects (``.mcap``, ``.db3`` or a bag
directory; ``--topic`` when it has several) replays like a recording; ``--record OUT.mcap``
writes the scenes sent and the predictions as Autoware messages and markers that Foxglove
opens (docs/service.md, "Replay").
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_cli.progress import Progress
from citf_core.errors import one_line

# The extra of pyproject.toml that installs each third-party module replay imports: a
# service-only install lacks the table readers.
EXTRAS = {"pandas": "data", "pyarrow": "data", "commonroad": "data", "mcap": "data",
          "rosbags": "data", "httpx": "service", "websockets": "service",
          "pydantic": "service"}  # fmt: skip


def register(subparsers: Any) -> None:
    """Add ``replay`` to the top-level parser."""
    p = subparsers.add_parser("replay", help="replay a recording against the service",
                              description=__doc__)  # fmt: skip
    p.add_argument("recording", type=Path, help="canonical table (.parquet/.csv), native file, "
                   "or ROS 2 bag / MCAP file of TrackedObjects")  # fmt: skip
    p.add_argument("--url", required=True, help="service base URL, e.g. http://127.0.0.1:8000")
    p.add_argument("--format", default=None, help="native format (ngsim, highd, commonroad, sumo)")
    p.add_argument("--sessions", type=int, default=1, help="concurrent sessions (default 1)")
    p.add_argument("--rate", type=float, default=None, help="snapshots per second per session "
                   "(default: every frame of the recording)")  # fmt: skip
    p.add_argument("--speed", type=float, default=1.0, help="x real time (default 1)")
    p.add_argument("--transport", choices=("http", "ws"), default="http")
    p.add_argument(
        "--offset", type=float, default=1.0, help="s between starts on one recording (default 1)"
    )
    p.add_argument("--duration", type=float, default=None, help="s of recording per session")
    p.add_argument("--timeout", type=float, default=10.0, help="s per request (default 10)")
    p.add_argument("--json", type=Path, default=None, dest="json_out", help="write the summary")
    p.add_argument("--topic", default=None, help="TrackedObjects topic of a bag with several")
    p.add_argument("--record", type=Path, default=None, help="write scenes and predictions "
                   "to this MCAP file (one session)")  # fmt: skip
    p.add_argument("--api-key", default=None, help="sent as Authorization: Bearer KEY")
    p.add_argument("--max-paths", type=int, default=None, help="ask for the K most probable "
                   "paths of each object (default: every path)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler: load, plan the sessions, replay (and record), print the summary."""
    if args.sessions < 1:
        raise CliError(f"--sessions must be >= 1, not {args.sessions}")
    if args.record is not None and args.sessions != 1:
        raise CliError(f"--record writes one session, not {args.sessions} (--sessions 1)")
    with needs_extras():
        from service.client import run_replay, summarize

        source = load_source(args.recording, args.format, args.topic)
    config, plans = _plan(args, source.recordings)
    with needs_extras():
        recorder = _recorder(args.record, source)
    total = sum(len(p.scenes) for p in plans)
    try:
        result = asyncio.run(
            _replay(run_replay, plans, config, total, not args.no_progress, recorder)
        )
    finally:
        if recorder is not None:
            recorder.close()
    summary = summarize(result)
    print("\n".join(summary.lines()))
    if recorder is not None:
        print(f"recorded {recorder.messages} messages to {args.record}")
    if args.json_out is not None:
        args.json_out.write_text(json.dumps(summary.as_dict(), indent=2) + "\n")
    if summary.requests and summary.ok == 0:
        raise CliError(f"no request succeeded against {args.url} (errors: {summary.errors})")
    return 0


def _plan(args: argparse.Namespace, recordings: list[Any]) -> tuple[Any, list[Any]]:
    """The replay's configuration and sessions; a CliError saying which option is wrong."""
    from service.client import ReplayConfig
    from service.client.replay import plan_sessions

    try:
        config = ReplayConfig(args.url, args.transport, args.speed, args.rate, args.timeout,
                              api_key=args.api_key, max_paths=args.max_paths)  # fmt: skip
        plans = plan_sessions(recordings, args.sessions, args.rate, args.offset, args.duration)
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    return config, plans


@contextlib.contextmanager
def needs_extras() -> Iterator[None]:
    """Turn the import of a missing third-party module into a CliError naming its extra."""
    try:
        yield
    except ModuleNotFoundError as exc:
        extra = EXTRAS.get((exc.name or "").partition(".")[0])
        if extra is None:
            raise
        raise CliError(
            f"{exc.name} is not installed (a service-only install?): pip install 'citf[{extra}]'"
        ) from exc


async def _replay(
    run_replay: Any, plans: list, config: Any, total: int, progress: bool, recorder: Any
) -> Any:
    on_answer = recorder.on_answer if recorder is not None else None
    with Progress("replay", "req", total, enabled=progress) as bar:
        return await run_replay(plans, config, lambda _sid, _record: bar.update(1), on_answer)


@dataclass(frozen=True)
class Source:
    """What was read: the recordings, and for a bag its UUIDs, frame and first stamp."""

    recordings: list[Any]
    uuids: dict[int, bytes] = field(default_factory=dict)
    frame_id: str = "map"
    stamp0_ns: int = 0


def load_source(path: Path, fmt: str | None, topic: str | None) -> Source:
    """A bag (by its suffix, or a rosbag2 directory) or a track table."""
    from citf_cli.replay_bag import is_bag

    if not path.exists():
        raise CliError(f"{path}: no such file or directory")
    if fmt is None and is_bag(path):
        from citf_cli.replay_bag import bag_recording

        try:
            recording, uuids, rows = bag_recording(path, topic)
        except ValueError as exc:
            raise CliError(one_line(exc)) from exc
        return Source([recording], uuids, rows.frame_id or "map", rows.stamp0_ns)
    if topic is not None:
        raise CliError(f"--topic is for a ROS 2 bag or MCAP file, not {path.suffix or path}")
    return Source(load_recordings(path, fmt))


def _recorder(path: Path | None, source: Source) -> Any:
    if path is None:
        return None
    from citf_cli.replay_bag import McapRecorder

    try:
        return McapRecorder(path, source.uuids, source.frame_id, source.stamp0_ns)
    except OSError as exc:
        raise CliError(f"cannot write {path}: {one_line(exc)}") from exc


def load_recordings(path: Path, fmt: str | None) -> list[Any]:
    """Every recording of the file as a :class:`service.client.Recording`."""
    if not path.exists():
        raise CliError(f"{path}: no such file or directory")
    from citf_core.data.sources import make_source
    from citf_core.data.table import read_track_table
    from service.client import Recording
    from service.client.recording import FIELDS

    try:
        table = read_track_table(path) if fmt is None else make_source(fmt).load(path)
    except (ValueError, OSError) as exc:
        raise CliError(f"cannot read {path}: {exc}") from exc
    except ImportError as exc:  # pandas without a Parquet engine: not a ModuleNotFoundError
        raise CliError(f"cannot read {path}: {one_line(exc)}; pip install 'citf[data]'") from exc
    if len(table) == 0:
        raise CliError(f"{path}: no rows")
    return [
        Recording(
            str(name),
            g["t"].to_numpy(float),
            g["vehicle_id"].to_numpy("int64"),
            {k: g[k].to_numpy(float) for k in FIELDS},
        )
        for name, g in table.groupby("recording", sort=True)
    ]
