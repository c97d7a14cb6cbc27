"""Answers are gzipped for clients that accept it, from about a kilobyte on."""

from __future__ import annotations

import gzip
import json

from fastapi.testclient import TestClient

from tests.service.conftest import stream_bodies


def _last_answer(client: TestClient, session: str, encoding: str) -> tuple[dict, bytes]:
    *history, last = stream_bodies(session)
    for body in history:
        assert client.post("/v1/predict", json=body).status_code == 200
    with client.stream("POST", "/v1/predict", json=last,
                       headers={"Accept-Encoding": encoding}) as r:  # fmt: skip
        assert r.status_code == 200
        raw = b"".join(r.iter_raw())  # the bytes on the wire, not decoded
        return dict(r.headers), raw


def test_predict_answers_are_gzipped_when_accepted(client: TestClient) -> None:
    plain_headers, plain = _last_answer(client, "plain", "identity")
    gz_headers, gz = _last_answer(client, "gzip", "gzip")
    assert "content-encoding" not in plain_headers
    assert (
        gz_headers["content-encoding"] == "gzip" and "accept-encoding" in gz_headers["vary"].lower()
    )
    assert len(gz) < len(plain) / 2.5  # zlib level 1 on path JSON
    same, other = json.loads(gzip.decompress(gz)), json.loads(plain)
    assert same["objects"] and same["objects"] == other["objects"]  # the same two scenes


def test_small_answers_stay_plain(client: TestClient) -> None:
    first = {**stream_bodies("small")[0], "kinematic_fallback": False}  # all pending: short
    r = client.post("/v1/predict", json=first, headers={"Accept-Encoding": "gzip"})
    assert r.status_code == 200 and r.json()["objects"] == []
    assert "content-encoding" not in r.headers
