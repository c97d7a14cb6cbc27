"""N concurrent sessions streaming recordings to the service at real time or faster."""

from __future__ import annotations

import asyncio
import math
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import httpx

from citf_client import Answer, AsyncCitfClient, AsyncSession
from citf_client.client import check_url
from service.client.accuracy import Accuracy, score_response
from service.client.recording import Recording, Scene


@dataclass(frozen=True)
class ReplayConfig:
    """How to replay: service URL, transport, pacing (``speed`` x real time) and limits."""

    url: str
    transport: Literal["http", "ws"] = "http"
    speed: float = 1.0
    rate_hz: float | None = None  # None: every frame of the recording
    timeout_s: float = 10.0
    max_wall_s: float | None = None  # stop sending after this long (bounded load runs)
    api_key: str | None = None
    max_paths: int | None = None  # the k most probable paths of each object (None: all)

    def __post_init__(self) -> None:
        check_url(self.url)
        if self.max_paths is not None and self.max_paths < 1:
            raise ValueError(f"max paths must be >= 1, not {self.max_paths}")
        if not self.speed > 0:
            raise ValueError(f"speed must be > 0, not {self.speed}")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"rate must be > 0 Hz, not {self.rate_hz}")
        if not 0 < self.timeout_s < math.inf:  # 0 or less failed every request, NaN crashed
            raise ValueError(f"timeout must be a positive number of seconds, not {self.timeout_s}")


@dataclass(frozen=True)
class SessionPlan:
    """One session: its id, the recording and the snapshots it sends (in time order)."""

    session_id: str
    recording: Recording
    scenes: list[Scene]


@dataclass(frozen=True)
class RequestRecord:
    t_s: float
    status: int | None  # None: no answer (refused connection, closed socket, timeout)
    latency_s: float
    replica: str | None
    resumed: bool  # sent with every vehicle's history
    predicted: int  # objects in the answer (0 when all targets were pending)


@dataclass
class SessionResult:
    session_id: str
    recording: str
    requests: list[RequestRecord] = field(default_factory=list)
    accuracy: Accuracy = field(default_factory=Accuracy)
    probes: int = 0
    lost: int = 0
    recreated: int = 0
    resumes: int = 0
    wall_s: float = 0.0


@dataclass(frozen=True)
class ReplayResult:
    sessions: list[SessionResult]
    wall_s: float


def plan_sessions(
    recordings: Sequence[Recording],
    n_sessions: int,
    rate_hz: float | None = None,
    offset_s: float = 1.0,
    duration_s: float | None = None,
    prefix: str | None = None,
) -> list[SessionPlan]:
    """Session i replays recording i mod R, starting (i div R) x ``offset_s`` later."""
    if n_sessions < 1 or not recordings:
        raise ValueError("need at least one session and one recording")
    if not 0 <= offset_s < math.inf:
        raise ValueError(f"offset must be a finite number of seconds >= 0, not {offset_s}")
    if duration_s is not None and not 0 < duration_s < math.inf:
        raise ValueError(f"duration must be a positive number of seconds, not {duration_s}")
    prefix = prefix or f"replay-{uuid.uuid4().hex[:8]}"
    plans = []
    for i in range(n_sessions):
        rec = recordings[i % len(recordings)]
        start = (i // len(recordings)) * offset_s
        scenes = rec.scenes(rate_hz, start, duration_s)
        if len(scenes) < 2:
            raise ValueError(
                f"session {i}: recording {rec.name!r} ({rec.duration_s:.1f} s) has fewer than"
                f" two snapshots after an offset of {start:.1f} s"
            )
        plans.append(SessionPlan(f"{prefix}-{i}", rec, scenes))
    return plans


async def run_replay(
    plans: Sequence[SessionPlan],
    config: ReplayConfig,
    on_request: Callable[[str, RequestRecord], None] | None = None,
    on_answer: Callable[[SessionPlan, Scene, Answer], None] | None = None,
) -> ReplayResult:
    """Run every session concurrently from one common start; ``on_request(session_id,
    record)`` follows each answer (progress bars, tests that act at a point of the replay),
    ``on_answer(plan, scene, answer)`` gets the answer itself (``--record``)."""
    limits = httpx.Limits(max_connections=2 * len(plans) + 4, max_keepalive_connections=None)
    async with AsyncCitfClient(
        config.url, api_key=config.api_key, timeout_s=config.timeout_s, limits=limits
    ) as client:
        wall0 = time.perf_counter() + 0.05
        options = {} if config.max_paths is None else {"max_paths": config.max_paths}
        sessions = [
            client.session(p.session_id, transport=config.transport, **options) for p in plans
        ]
        results = await asyncio.gather(
            *(
                _run_session(p, s, config, wall0, on_request, on_answer)
                for p, s in zip(plans, sessions, strict=True)
            )
        )
    return ReplayResult(list(results), time.perf_counter() - wall0)


async def _run_session(
    plan: SessionPlan,
    session: AsyncSession,
    config: ReplayConfig,
    wall0: float,
    on_request: Callable[[str, RequestRecord], None] | None,
    on_answer: Callable[[SessionPlan, Scene, Answer], None] | None,
) -> SessionResult:
    out = SessionResult(plan.session_id, plan.recording.name)
    t_first = plan.scenes[0].t_s
    async with session:
        for scene in plan.scenes:
            if config.max_wall_s is not None and time.perf_counter() > wall0 + config.max_wall_s:
                break
            due = wall0 + (scene.t_s - t_first) / config.speed
            await asyncio.sleep(max(0.0, due - time.perf_counter()))
            answer = await session.send_raw(scene.t_s, plan.recording.vehicles(scene))
            _record(out, plan.recording, scene.t_s, answer, session.resumed)
            if on_answer is not None:
                on_answer(plan, scene, answer)
            if on_request is not None:
                on_request(plan.session_id, out.requests[-1])
    out.wall_s = time.perf_counter() - wall0
    state = session.state
    out.probes, out.lost, out.recreated = session.probes, state.lost, state.recreated
    out.resumes = state.resumes
    return out


def _record(
    out: SessionResult, recording: Recording, t_s: float, answer: Answer, resumed: bool
) -> None:
    objects = len(answer.body.get("objects", [])) if answer.body else 0
    record = RequestRecord(t_s, answer.status, answer.latency_s, answer.replica, resumed, objects)
    out.requests.append(record)
    if answer.status == 200 and answer.body is not None:
        out.accuracy.add(score_response(recording, t_s, answer.body))
