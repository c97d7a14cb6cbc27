"""``citf serve --model DIR [--host H] [--port P]``: run the prediction service (uvicorn).

Other settings come from ``CITF_*`` environment variables (see docs/service.md). A
missing, corrupt or mismatched model, or an invalid setting, is a one-line error.
"""

from __future__ import annotations

import argparse
import gc
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError


def register(subparsers: Any) -> None:
    """Add ``serve`` to the top-level parser."""
    p = subparsers.add_parser(
        "serve", help="run the online prediction service", description=__doc__
    )
    p.add_argument("--model", type=Path, default=None, help="exported model directory")
    p.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="port (default 8000)")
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
        raise CliError(f"invalid setting {field} (CITF_{field.upper()}): {first['msg']}") from exc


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


def run(args: argparse.Namespace) -> int:
    """Handler: check the settings and the model, then serve until interrupted."""
    import uvicorn

    from citf_core.model import load_exported
    from citf_core.runtime import keep_freed_memory
    from service.app import create_app

    settings = load_settings(args)
    try:
        model = load_exported(settings.model_path)
    except ValueError as exc:
        raise CliError(f"cannot serve model {settings.model_path}: {exc}") from exc
    _check_listen(settings.host, settings.port)
    app = create_app(settings, model)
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
    )
    return 0
