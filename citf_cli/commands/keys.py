"""``citf keys add --file KEYS.json --name TENANT``: make an API key for ``citf serve``.

The key is printed once and only its SHA-256 is written to the key file (created if
missing; the service re-reads it when it changes, so a key added or removed there takes
effect without a restart). ``citf keys hash`` prints the hash of a key read from stdin,
for ``CITF_API_KEYS``. See docs/service.md, "Security model".
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys
import tempfile
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError

KEY_BYTES = 32  # 256 random bits, URL-safe base64


def register(subparsers: Any) -> None:
    """Add ``keys`` to the top-level parser."""
    p = subparsers.add_parser("keys", help="make API keys for citf serve", description=__doc__)
    sub = p.add_subparsers(dest="keys_command", metavar="ACTION")
    sub.required = True
    add = sub.add_parser("add", help="make a key, print it, append its hash to the file")
    add.add_argument("--file", type=Path, required=True, help="key file (JSON list)")
    add.add_argument("--name", required=True, help="tenant name (the metrics label)")
    add.add_argument("--max-sessions", type=int, default=None, help="this tenant's sessions")
    add.add_argument("--rate-per-s", type=float, default=None, help="this tenant's requests/s")
    add.set_defaults(handler=run_add)
    hashed = sub.add_parser("hash", help="print the SHA-256 of a key read from stdin")
    hashed.set_defaults(handler=run_hash)


def run_add(args: argparse.Namespace) -> int:
    """Handler: a new key for ``--name``; the file is replaced atomically."""
    from pydantic import ValidationError

    from service.tenants import KEY_LIST, KeyEntry, hash_key, read_key_file

    try:
        entries = read_key_file(args.file) if args.file.exists() else []
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    key = secrets.token_urlsafe(KEY_BYTES)
    limits = {"max_sessions": args.max_sessions, "rate_per_s": args.rate_per_s}
    try:
        entry = KeyEntry(
            name=args.name,
            sha256=hash_key(key),
            **{k: v for k, v in limits.items() if v is not None},
        )
    except ValidationError as exc:
        first = exc.errors()[0]
        raise CliError(f"--{str(first['loc'][0]).replace('_', '-')}: {first['msg']}") from exc
    text = KEY_LIST.dump_json([*entries, entry], exclude_none=True, indent=2).decode()
    _write_atomically(args.file, text + "\n")
    print(key)
    print(f"added a key of tenant {args.name!r} to {args.file}", file=sys.stderr)
    return 0


def run_hash(args: argparse.Namespace) -> int:
    """Handler: the hash of the key on stdin, as a CITF_API_KEYS entry."""
    from service.tenants import hash_key

    key = sys.stdin.readline().strip()
    if not key:
        raise CliError("no key on stdin")
    print(json.dumps({"name": "TENANT", "sha256": hash_key(key)}))
    return 0


def _write_atomically(path: Path, text: str) -> None:
    """Write beside ``path`` and rename over it: the service never reads half a file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent or Path("."), prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o600)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
