"""Progress of the CLI's long commands, shaped for where stderr goes.

On a terminal: a tqdm bar. Elsewhere (a log file, a pipe, CI): carriage-return redraws
would fill the log, so at most one plain line every ``interval_s``. tqdm belongs to the
``data`` extra; without it the plain lines are used on a terminal as well.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any, TextIO

INTERVAL_S = 30.0


def is_terminal(stream: TextIO | None = None) -> bool:
    """Whether ``stream`` (default: the current ``sys.stderr``) is a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class Progress:
    """Counts work done: a tqdm bar on a terminal, a line every ``interval_s`` otherwise.

    ``delay_s``: nothing is shown before that much time has passed (short runs stay quiet).
    ``enabled=False`` shows nothing at all. Use as a context manager or call ``close``.
    """

    def __init__(
        self,
        desc: str,
        unit: str,
        total: int | None = None,
        *,
        enabled: bool = True,
        delay_s: float = 0.0,
        interval_s: float = INTERVAL_S,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.desc, self.unit, self.total, self.n = desc, unit, total, 0
        self._stream = sys.stderr if stream is None else stream
        self._clock, self._interval_s = clock, interval_s
        self._started = clock()
        self._next = self._started + max(delay_s, interval_s)
        self._shown = -1  # the count of the last line written; -1: none yet
        self._bar: Any = None
        self._enabled = enabled
        if enabled and is_terminal(self._stream):
            self._bar = _tqdm_bar(desc, unit, total, delay_s, self._stream)

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done."""
        self.n += n
        if self._bar is not None:
            self._bar.update(n)
        elif self._enabled and self._clock() >= self._next:
            self._write_line()
            self._next = self._clock() + self._interval_s

    def close(self) -> None:
        """End the bar; a final line where progress lines were written."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self._shown not in (-1, self.n):
            self._write_line()

    def _write_line(self) -> None:
        done = f"{self.n}/{self.total}" if self.total else f"{self.n}"
        pct = f" ({100 * self.n / self.total:.0f}%)" if self.total else ""
        elapsed = self._clock() - self._started
        print(f"{self.desc}: {done} {self.unit}{pct}, {elapsed:.0f} s", file=self._stream)
        self._stream.flush()
        self._shown = self.n

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _tqdm_bar(desc: str, unit: str, total: int | None, delay_s: float, stream: TextIO) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # the service-only install: plain lines instead
        return None
    return tqdm(desc=desc, unit=unit, total=total, delay=delay_s, file=stream)
