"""The ``citf`` console script.

Each subcommand lives in its own module under :mod:`citf_cli.commands` and exposes
``register(subparsers)``; modules are discovered, so adding a command adds one file.
Heavy imports (torch, pandas, fastapi) happen inside the command's handler, so
``citf --help`` stays fast.

Errors a user can fix raise :class:`CliError`: one line on stderr, exit code 2; so are
the errors of the files the user named (``FILE_ERRORS``: missing or misplaced paths,
truncated archives, XML that does not parse), wherever they are raised.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from citf_cli import commands
from citf_cli.errors import FILE_ERRORS, CliError
from citf_core.errors import one_line


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every discovered subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="citf",
        description="CITF trajectory prediction: features, data, training, evaluation, serving.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv``, run the chosen command and return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.handler(args)
    except CliError as exc:  # one line whatever the message holds (paths, nested errors)
        print(f"citf {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except FILE_ERRORS as exc:  # a path or file the user gave, wherever it was read
        print(f"citf {args.command}: error: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"citf {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
