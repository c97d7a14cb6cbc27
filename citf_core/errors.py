"""The one-line form of an exception, for messages that name a file or an option."""

from __future__ import annotations


def one_line(exc: BaseException, *, first_only: bool = False) -> str:
    """The exception's message on one line (its type's name when it has none).

    ``first_only`` keeps only the message's first line: torch's and pandas' messages run to
    many lines of context, where the first says what went wrong."""
    text = str(exc).strip()
    if first_only and text:
        text = text.splitlines()[0]
    return " ".join(text.split()) or type(exc).__name__
