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

from service.client.accuracy import Accuracy, score_response
from service.client.recording import Recording, Scene
from service.client.resume import ResumeState
from service.client.transport import (
    SESSION_HEADER,
    Answer,
    HttpTransport,
    Transport,
    WsTransport,
)


@dataclass(frozen=True)
class ReplayConfig:
    """How to replay: service URL, transport, pacing (``speed`` x real time) and limits."""

    url: str
    transport: Literal["http", "ws"] = "http"
    speed: float = 1.0
    rate_hz: float | None = None  # None: every frame of the recording
    timeout_s: float = 10.0
    max_wall_s: float | None = None  # stop sending after this long (bounded load runs)

    def __post_init__(self) -> None:
        if not self.url.startswith(("http://", "https://")):
            raise ValueError(f"url must start with http:// or https://, not {self.url!r}")
        if not self.speed > 0:
            raise ValueError(f"speed must be > 0, not {self.speed}")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"rate must be > 0 Hz, not {self.rate_hz}")
        if not 0 < self.timeout_s < math.inf:  # 0 or less failed every request, NaN crashed
            raise ValueError(f"timeout must be a positive number of seconds, not {self.timeout_s}")
        try:
            port = httpx.URL(self.url).port
        except httpx.InvalidURL as exc:
            raise ValueError(f"url {self.url!r} is not a valid URL: {exc}") from exc
        if port is not None and not 0 < port < 65536:
            raise ValueError(f"url {self.url!r}: port {port} is not in 1-65535")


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
) -> ReplayResult:
    """Run every session concurrently from one common start; ``on_request(session_id,
    record)`` follows each answer (progress bars, tests that act at a point of the replay)."""
    limits = httpx.Limits(max_connections=2 * len(plans) + 4, max_keepalive_connections=None)
    async with httpx.AsyncClient(
        base_url=config.url, timeout=config.timeout_s, limits=limits
    ) as http:
        wall0 = time.perf_counter() + 0.05
        results = await asyncio.gather(
            *(_run_session(p, config, http, wall0, on_request) for p in plans)
        )
    return ReplayResult(list(results), time.perf_counter() - wall0)


def _transport(config: ReplayConfig, http: httpx.AsyncClient, session_id: str) -> Transport:
    if config.transport == "ws":
        ws_url = "ws" + config.url.removeprefix("http")
        return WsTransport(ws_url, session_id, config.timeout_s)
    return HttpTransport(http, session_id)


async def _run_session(
    plan: SessionPlan,
    config: ReplayConfig,
    http: httpx.AsyncClient,
    wall0: float,
    on_request: Callable[[str, RequestRecord], None] | None,
) -> SessionResult:
    out = SessionResult(plan.session_id, plan.recording.name)
    state, transport = ResumeState(), _transport(config, http, plan.session_id)
    t_first = plan.scenes[0].t_s
    try:
        for scene in plan.scenes:
            if config.max_wall_s is not None and time.perf_counter() > wall0 + config.max_wall_s:
                break
            due = wall0 + (scene.t_s - t_first) / config.speed
            await asyncio.sleep(max(0.0, due - time.perf_counter()))
            if state.suspect:
                await _probe(http, plan.session_id, state, out)
            vehicles = plan.recording.vehicles(scene)
            resumed = state.resume_next
            answer = await transport.send(state.body(plan.session_id, scene.t_s, vehicles))
            state.on_answer(answer.status, answer.body, {v["id"] for v in vehicles})
            _record(out, plan.recording, scene.t_s, answer, resumed)
            if on_request is not None:
                on_request(plan.session_id, out.requests[-1])
    finally:
        await transport.close()
    out.wall_s = time.perf_counter() - wall0
    out.lost, out.recreated, out.resumes = state.lost, state.recreated, state.resumes
    return out


async def _probe(
    http: httpx.AsyncClient, session_id: str, state: ResumeState, out: SessionResult
) -> None:
    """Ask whether the replica that now serves the session knows it (404: lost)."""
    headers = {SESSION_HEADER: session_id}
    out.probes += 1
    try:
        r = await http.get(f"/v1/sessions/{session_id}", headers=headers)
        info = r.json() if r.status_code == 200 else None
        if state.on_probe(r.status_code, info):
            await http.delete(f"/v1/sessions/{session_id}", headers=headers)
    except (httpx.TransportError, ValueError):
        state.on_probe(None, None)


def _record(
    out: SessionResult, recording: Recording, t_s: float, answer: Answer, resumed: bool
) -> None:
    objects = len(answer.body.get("objects", [])) if answer.body else 0
    record = RequestRecord(t_s, answer.status, answer.latency_s, answer.replica, resumed, objects)
    out.requests.append(record)
    if answer.status == 200 and answer.body is not None:
        out.accuracy.add(score_response(recording, t_s, answer.body))
