"""The numbers of a replay: requests, errors by status, latency, rate, online accuracy."""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from service.client.accuracy import Accuracy
from service.client.replay import ReplayResult

PERCENTILES = (50, 90, 99)


@dataclass(frozen=True)
class Summary:
    """Over all sessions; latencies in ms over the requests that got an answer."""

    sessions: int
    requests: int
    ok: int
    errors: dict[str, int]  # status (or "no-answer") -> count
    latency_ms: dict[str, float | None]  # p50, p90, p99, max
    wall_s: float
    achieved_rate_hz: float  # requests per second, all sessions together
    per_session_rate_hz: float
    ade_m: float | None
    fde_m: float | None
    scored: int  # predictions whose future is in the recording
    probes: int
    lost: int
    recreated: int
    resumes: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def lines(self) -> list[str]:
        lat = self.latency_ms
        errs = ", ".join(f"{k}: {v}" for k, v in sorted(self.errors.items())) or "none"
        acc = (
            f"ADE {self.ade_m:.2f} m, FDE {self.fde_m:.2f} m over {self.scored} predictions"
            if self.ade_m is not None and self.fde_m is not None
            else "no prediction with its future in the recording"
        )
        return [
            f"sessions {self.sessions}, requests {self.requests}, ok {self.ok}, errors: {errs}",
            "latency ms: " + ", ".join(f"{k} {_ms(v)}" for k, v in lat.items()),
            f"rate: {self.achieved_rate_hz:.1f} req/s in {self.wall_s:.1f} s"
            f" ({self.per_session_rate_hz:.1f} per session)",
            f"accuracy: {acc}",
            f"resume: {self.probes} probes, {self.lost} lost (404), {self.recreated} recreated,"
            f" {self.resumes} resumed with history",
        ]


def summarize(result: ReplayResult) -> Summary:
    records = [r for s in result.sessions for r in s.requests]
    answered = np.array([r.latency_s for r in records if r.status is not None]) * 1e3
    latency: dict[str, float | None] = {f"p{p}": None for p in PERCENTILES}
    latency["max"] = None
    if answered.size:
        latency.update({f"p{p}": float(np.percentile(answered, p)) for p in PERCENTILES})
        latency["max"] = float(answered.max())
    errors = Counter("no-answer" if r.status is None else str(r.status) for r in records)
    errors.pop("200", None)
    acc = Accuracy()
    for s in result.sessions:
        acc.add(s.accuracy)
    wall = max(result.wall_s, 1e-9)
    rates = [len(s.requests) / s.wall_s for s in result.sessions if s.wall_s > 0]
    return Summary(
        sessions=len(result.sessions),
        requests=len(records),
        ok=sum(r.status == 200 for r in records),
        errors=dict(errors),
        latency_ms=latency,
        wall_s=result.wall_s,
        achieved_rate_hz=len(records) / wall,
        per_session_rate_hz=float(np.mean(rates)) if rates else 0.0,
        ade_m=acc.ade_m,
        fde_m=acc.fde_m,
        scored=acc.count,
        probes=sum(s.probes for s in result.sessions),
        lost=sum(s.lost for s in result.sessions),
        recreated=sum(s.recreated for s in result.sessions),
        resumes=sum(s.resumes for s in result.sessions),
    )


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"
