"""A session: snapshots in time order over one transport, with the replica-failover resume.

Before each snapshot of a suspect session the client asks ``GET /v1/sessions/{id}``
(:mod:`citf_client.resume` decides what the answer means); a lost or recreated session's
next snapshot carries every vehicle's recent history, which rebuilds it on whichever
replica now serves it. ``send_raw`` never raises (load tools count failures); ``send``
returns a typed :class:`~citf_client.models.Prediction` or raises :class:`CitfError`.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterable, Iterator, Sequence
from typing import Any

import httpx

from citf_client.errors import CitfError
from citf_client.models import Prediction, VehicleLike, vehicle_dicts
from citf_client.resume import ResumeState
from citf_client.transport import SESSION_HEADER, Answer, SyncTransport, Transport

Snapshot = tuple[float, Sequence[VehicleLike]]  # (timestamp in s, vehicles)


class AsyncSession:
    """One session of an :class:`~citf_client.AsyncCitfClient` (HTTP or its WebSocket)."""

    def __init__(
        self, http: httpx.AsyncClient, session_id: str, transport: Transport, **options: Any
    ) -> None:
        self.http, self.session_id, self.transport = http, session_id, transport
        self.options = options  # extra request fields: targets, max_paths, ...
        self.state = ResumeState()
        self.probes = 0
        self.resumed = False  # the last snapshot carried every vehicle's history

    async def send_raw(self, timestamp: float, vehicles: Sequence[VehicleLike]) -> Answer:
        """Send one snapshot (probing first when suspect); the answer as it came."""
        if self.state.suspect:
            await self._probe()
        self.resumed = self.state.resume_next
        sent = vehicle_dicts(vehicles)
        body = {**self.state.body(self.session_id, timestamp, sent), **self.options}
        answer = await self.transport.send(body)
        self.state.on_answer(answer.status, answer.body, {v["id"] for v in sent})
        return answer

    async def send(self, timestamp: float, vehicles: Sequence[VehicleLike]) -> Prediction:
        """Send one snapshot; its prediction, or :class:`CitfError` for a failed answer."""
        return typed(await self.send_raw(timestamp, vehicles))

    async def stream(self, snapshots: Iterable[Snapshot]) -> AsyncIterator[Prediction]:
        """The prediction of each ``(timestamp, vehicles)`` in turn."""
        for timestamp, vehicles in snapshots:
            yield await self.send(timestamp, vehicles)

    async def close(self) -> None:
        """Close the transport (the server keeps the session until its TTL)."""
        await self.transport.close()

    async def __aenter__(self) -> AsyncSession:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def _probe(self) -> None:
        headers = {SESSION_HEADER: self.session_id}
        self.probes += 1
        try:
            r = await self.http.get(f"/v1/sessions/{self.session_id}", headers=headers)
            info = r.json() if r.status_code == 200 else None
            if self.state.on_probe(r.status_code, info):
                await self.http.delete(f"/v1/sessions/{self.session_id}", headers=headers)
        except (httpx.TransportError, ValueError):
            self.state.on_probe(None, None)


class Session:
    """The sync form of :class:`AsyncSession` (a :class:`~citf_client.CitfClient`'s)."""

    def __init__(
        self, http: httpx.Client, session_id: str, transport: SyncTransport, **options: Any
    ) -> None:
        self.http, self.session_id, self.transport = http, session_id, transport
        self.options = options
        self.state = ResumeState()
        self.probes = 0
        self.resumed = False  # the last snapshot carried every vehicle's history

    def send_raw(self, timestamp: float, vehicles: Sequence[VehicleLike]) -> Answer:
        """Send one snapshot (probing first when suspect); the answer as it came."""
        if self.state.suspect:
            self._probe()
        self.resumed = self.state.resume_next
        sent = vehicle_dicts(vehicles)
        body = {**self.state.body(self.session_id, timestamp, sent), **self.options}
        answer = self.transport.send(body)
        self.state.on_answer(answer.status, answer.body, {v["id"] for v in sent})
        return answer

    def send(self, timestamp: float, vehicles: Sequence[VehicleLike]) -> Prediction:
        """Send one snapshot; its prediction, or :class:`CitfError` for a failed answer."""
        return typed(self.send_raw(timestamp, vehicles))

    def stream(self, snapshots: Iterable[Snapshot]) -> Iterator[Prediction]:
        """The prediction of each ``(timestamp, vehicles)`` in turn."""
        for timestamp, vehicles in snapshots:
            yield self.send(timestamp, vehicles)

    def close(self) -> None:
        """Close the transport (the server keeps the session until its TTL)."""
        self.transport.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _probe(self) -> None:
        headers = {SESSION_HEADER: self.session_id}
        self.probes += 1
        try:
            r = self.http.get(f"/v1/sessions/{self.session_id}", headers=headers)
            info = r.json() if r.status_code == 200 else None
            if self.state.on_probe(r.status_code, info):
                self.http.delete(f"/v1/sessions/{self.session_id}", headers=headers)
        except (httpx.TransportError, ValueError):
            self.state.on_probe(None, None)


def typed(answer: Answer) -> Prediction:
    """The answer's :class:`Prediction`; :class:`CitfError` unless it is a 200 with a body."""
    if answer.status != 200 or answer.body is None:
        raise CitfError.from_answer(answer.status, answer.body, answer.error)
    return Prediction.model_validate(answer.body)
