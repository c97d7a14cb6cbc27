"""``citf serve``'s connection limits on a real server (127.0.0.1, a free port): the request
head is bounded, and connections that send no request head are closed."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from citf_cli.main import main
from tests.service.conftest import model_dir, stream_bodies
from tests.service.serve import running_server

__all__ = ["model_dir"]  # the fixture: one untrained exported model

TIMEOUT_S = 1  # --keep-alive-timeout-s
HEAD_BYTES = 4096  # --max-header-bytes


@dataclass
class Server:
    port: int

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def connect(self) -> socket.socket:
        return socket.create_connection(("127.0.0.1", self.port), timeout=10)


@pytest.fixture(scope="module")
def server(model_dir: Path) -> Iterator[Server]:
    limits = ("--max-header-bytes", str(HEAD_BYTES), "--keep-alive-timeout-s", str(TIMEOUT_S))
    with running_server(model_dir, *limits, CITF_WARMUP="false") as port:
        yield Server(port)


def _closed_within(sock: socket.socket, seconds: float) -> float:
    """Seconds until the server closed ``sock`` (reading and discarding any answer)."""
    started = time.monotonic()
    sock.settimeout(seconds)
    try:
        while sock.recv(65536):
            pass
    except TimeoutError:
        pytest.fail(f"the connection was still open after {seconds} s")
    return time.monotonic() - started


def _answer(sock: socket.socket) -> tuple[int, bytes]:
    """Status and body of the answer on ``sock`` (read until the server closes it)."""
    sock.settimeout(10)
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split(b" ", 2)[1]), body


def test_a_request_head_over_the_limit_is_431_and_closed(server: Server) -> None:
    head = b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * HEAD_BYTES + b"\r\n\r\n"
    with server.connect() as sock:  # the head in one read
        sock.sendall(head)
        status, body = _answer(sock)
    assert status == 431 and json.loads(body)["error"]["field"] == "headers"
    # A header line without end is refused once past the limit; the server closes with
    # unread data, so the client sees a reset rather than the 431.
    with server.connect() as sock, pytest.raises((BrokenPipeError, ConnectionResetError)):
        sock.sendall(b"GET /healthz HTTP/1.1\r\nX-Big: " + b"a" * 50_000_000)
        _answer(sock)
    ok = httpx.get(f"{server.url}/healthz", headers={"X-Fine": "a" * (HEAD_BYTES // 2)})
    assert ok.status_code == 200


def test_bodies_do_not_count_as_head(server: Server) -> None:
    with httpx.Client(base_url=server.url, timeout=10) as c:
        bodies = stream_bodies("big", 0.0, n=150)  # a body of many head limits
        assert len(json.dumps(bodies[0])) > 2 * HEAD_BYTES
        assert c.post("/v1/predict", json=bodies[0]).status_code == 200
        too_big = c.post("/v1/predict", content=b"x" * 3_000_000, headers=JSON)
        assert too_big.status_code == 413 and too_big.json()["error"]["field"] == "body"
        assert c.get("/healthz").status_code == 200


JSON = {"content-type": "application/json"}


def test_a_connection_that_sends_nothing_is_closed(server: Server) -> None:
    with server.connect() as sock:
        assert _closed_within(sock, TIMEOUT_S + 4) >= TIMEOUT_S - 0.2


def test_a_request_head_dribbled_for_longer_than_the_timeout_is_closed(server: Server) -> None:
    head = b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"a" * 200
    with server.connect() as sock:
        started = time.monotonic()
        with pytest.raises((BrokenPipeError, ConnectionResetError)):
            for byte in head:
                sock.sendall(bytes([byte]))
                time.sleep(0.05)
        assert time.monotonic() - started < TIMEOUT_S + 3


def test_an_idle_keep_alive_connection_is_closed_after_an_answer(server: Server) -> None:
    with server.connect() as sock:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        started = time.monotonic()
        assert _answer(sock)[0] == 200  # read until closed
        assert time.monotonic() - started < TIMEOUT_S + 4


def test_a_websocket_outlives_the_keep_alive_timeout(server: Server) -> None:
    ws_url = server.url.replace("http", "ws") + "/v1/stream?session_id=idle-ws"
    with connect(ws_url, open_timeout=10) as ws:
        time.sleep(TIMEOUT_S + 1)
        ws.send(json.dumps(stream_bodies("idle-ws", 0.0)[0]))
        assert "objects" in ws.recv(timeout=10)


@pytest.mark.parametrize(
    ("flag", "value"), [("--max-header-bytes", "10"), ("--keep-alive-timeout-s", "0")]
)
def test_limits_out_of_range_are_a_one_line_error(
    model_dir: Path, capsys: pytest.CaptureFixture[str], flag: str, value: str
) -> None:
    assert main(["serve", "--model", str(model_dir), flag, value]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and flag in err
