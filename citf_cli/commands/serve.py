"""``citf serve --model DIR [--host H] [--port P]``: run the prediction service (uvicorn).

Other settings come from ``CITF_*`` environment variables (see docs/service.md). A
missing, corrupt or mismatched model, or an invalid setting, is a one-line error.
The HTTP server bounds a request's head (``--max-header-bytes``) and closes a connection
that sends no complete request head for ``--keep-alive-timeout-s``, from its opening as
after each answer, so that idle or slow clients cannot hold memory or file descriptors.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError

# h11's own default head limit, and uvicorn's keep-alive timeout
MAX_HEADER_BYTES = 16 * 1024
KEEP_ALIVE_TIMEOUT_S = 5


def register(subparsers: Any) -> None:
    """Add ``serve`` to the top-level parser."""
    p = subparsers.add_parser(
        "serve", help="run the online prediction service", description=__doc__
    )
    p.add_argument("--model", type=Path, default=None, help="exported model directory")
    p.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="port (default 8000)")
    p.add_argument(
        "--max-header-bytes",
        type=int,
        default=MAX_HEADER_BYTES,
        help="largest request line plus headers; a larger one gets 400 and is closed "
        f"(default {MAX_HEADER_BYTES})",
    )
    p.add_argument(
        "--keep-alive-timeout-s",
        type=int,
        default=KEEP_ALIVE_TIMEOUT_S,
        help="close a connection that sends no complete request head for this long, "
        f"counted from its opening or its last answer (default {KEEP_ALIVE_TIMEOUT_S})",
    )
    p.set_defaults(handler=run)


def load_settings(args: argparse.Namespace) -> Any:
    """ServiceSettings from the environment, overridden by the command line."""
    from pydantic import ValidationError

    from service.settings import ServiceSettings

    given = {"model_path": args.model, "host": args.host, "port": args.port}
    try:
        return ServiceSettings(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(p) for p in first["loc"])
        what = f"invalid setting {field} (CITF_{field.upper()})" if field else "invalid settings"
        raise CliError(f"{what}: {first['msg']}") from exc


def _check_listen(host: str, port: int) -> None:
    """CliError unless this process can listen on host:port (uvicorn would exit 3 with its
    own log lines: the port in use, a host that is not this machine's)."""
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
        family, kind, proto, _, address = infos[0]
        with socket.socket(family, kind, proto) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn binds
            probe.bind(address)
    except OSError as exc:
        raise CliError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from exc


def _check_limits(args: argparse.Namespace) -> None:
    if not 1024 <= args.max_header_bytes <= 1024 * 1024:
        raise CliError(f"--max-header-bytes {args.max_header_bytes}: not in [1024, 1048576]")
    if not 1 <= args.keep_alive_timeout_s <= 3600:
        raise CliError(f"--keep-alive-timeout-s {args.keep_alive_timeout_s}: not in [1, 3600]")


def bounded_h11_protocol() -> type[asyncio.Protocol]:
    """uvicorn's h11 protocol with two bounds uvicorn lacks.

    The request head (request line and headers, up to the blank line) is at most
    ``h11_max_incomplete_event_size`` bytes, else 431 in the error contract and the
    connection closed: h11 checks its buffer only while a head is incomplete, so a head
    that arrives in one read passed, and httptools has no bound at all. The keep-alive
    timer runs from the moment a connection opens and keeps running while a head arrives
    in pieces: uvicorn arms it only after an answer, so a client that connected and sent
    nothing, or a byte at a time, was never closed.
    """
    import json
    import re

    import h11
    from uvicorn.protocols.http.h11_impl import H11Protocol

    from service.api.errors import error_body

    head_end = re.compile(rb"\n\r?\n")  # h11's own end of a head

    class BoundedH11Protocol(H11Protocol):
        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self.timeout_keep_alive_task = self.loop.call_later(
                self.timeout_keep_alive, self.timeout_keep_alive_handler
            )

        def data_received(self, data: bytes) -> None:
            awaiting = self._awaiting_head()
            limit = self.config.h11_max_incomplete_event_size or MAX_HEADER_BYTES
            if awaiting and _head_size(self.conn.trailing_data[0] + data) > limit:
                self._refuse_head(limit)
                return
            waiting = self.timeout_keep_alive_task  # uvicorn cancels it on any data
            super().data_received(data)
            if awaiting and waiting is not None and self._awaiting_head():
                self.timeout_keep_alive_task = self.loop.call_at(
                    waiting.when(), self.timeout_keep_alive_handler
                )

        def _awaiting_head(self) -> bool:
            """Between requests (h11's client state IDLE: not in a request nor its body)
            on a connection that is still HTTP (not closed, not a WebSocket)."""
            if self.transport.is_closing() or self.transport.get_protocol() is not self:
                return False
            return self.conn.their_state is h11.IDLE

        def _refuse_head(self, limit: int) -> None:
            message = f"request line and headers larger than {limit} bytes"
            body = json.dumps(error_body("too_large", "headers", message)).encode()
            self.transport.write(
                b"HTTP/1.1 431 Request Header Fields Too Large\r\n"
                b"content-type: application/json\r\nconnection: close\r\n"
                b"content-length: %d\r\n\r\n%s" % (len(body), body)
            )
            self._unset_keepalive_if_required()
            self.transport.close()

    def _head_size(buffered: bytes) -> int:
        match = head_end.search(buffered)
        return match.end() if match else len(buffered)

    return BoundedH11Protocol


def run(args: argparse.Namespace) -> int:
    """Handler: check the settings and the model, then serve until interrupted."""
    import uvicorn

    from citf_core.runtime import keep_freed_memory
    from service.app import create_app, load_service_model

    settings = load_settings(args)
    _check_limits(args)
    try:
        model = load_service_model(settings)
    except ValueError as exc:
        raise CliError(f"cannot serve model {settings.model_path}: {exc}") from exc
    _check_listen(settings.host, settings.port)
    try:
        app = create_app(settings, model)
    except ValueError as exc:  # the key file: missing, or not a list of keys
        raise CliError(f"cannot serve: {exc}") from exc
    # Process-wide acts belong to the process, not to create_app (tests build many apps):
    # malloc keeps freed memory, so a request's 0.1-1 MB arrays stop page-faulting
    # (docs/performance.md); what is loaded so far (torch, the model, FastAPI) lives as
    # long as the process, and freezing it keeps full (gen 2) collections from walking it.
    keep_freed_memory()
    gc.freeze()
    uvicorn.run(
        app,
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level,
        # twice the limit: a message over it gets the in-band 413 and the socket stays
        # open; only one over twice the limit is cut by uvicorn (close code 1009)
        ws_max_size=2 * settings.max_body_bytes,
        http=bounded_h11_protocol(),
        h11_max_incomplete_event_size=args.max_header_bytes,
        timeout_keep_alive=args.keep_alive_timeout_s,
    )
    return 0
