"""What the model costs: a line ``a + b · targets`` per forward pass, fitted robustly to
the recent passes.

The inference worker feeds it every pass; admission asks it how long the model needs for
the targets ahead of a new request, run in passes of at most ``max_batch``. The slope is
the Theil-Sen estimate (the median of the slopes between pairs of passes of different
sizes) and the fixed cost the upper quartile of what each pass took beyond it, so that
the passes in which TorchScript compiles or re-specialises for a new batch size (tens of
times a typical pass) do not hold the estimate up, while a machine slowed by other load
raises it within a few passes. Small passes then do not make a large one look as dear as
that many small ones. The first passes of a process compile (the warm-up's, where it
runs) and are left out. With passes of one size only, the time is taken as proportional
to the targets.
"""

from __future__ import annotations

import math
import statistics
import threading
from collections import deque


class ForwardCost:
    """The fitted line over the last ``window`` passes, after the first ``skip``."""

    def __init__(self, window: int = 16, skip: int = 2) -> None:
        self._lock = threading.Lock()
        self._passes: deque[tuple[int, float]] = deque(maxlen=window)
        self._skip = skip
        self._line = (0.0, 0.0)

    def observe(self, targets: int, seconds: float) -> None:
        """One forward pass of ``targets`` rows that took ``seconds``."""
        with self._lock:
            if self._skip > 0:
                self._skip -= 1
            elif targets > 0:
                self._passes.append((targets, seconds))
                self._line = _fit(list(self._passes))

    def line(self) -> tuple[float, float]:
        """(a seconds per pass, b seconds per target); (0, 0) before any pass counts."""
        with self._lock:
            return self._line

    def seconds(self, targets: int, max_batch: int = 1) -> float:
        """Model time for ``targets`` rows in passes of at most ``max_batch``."""
        if targets <= 0:
            return 0.0
        a, b = self.line()
        return math.ceil(targets / max_batch) * a + b * targets


def _fit(passes: list[tuple[int, float]]) -> tuple[float, float]:
    slopes = [
        (t2 - t1) / (n2 - n1)
        for i, (n1, t1) in enumerate(passes)
        for n2, t2 in passes[i + 1 :]
        if n2 != n1
    ]
    if not slopes:
        return 0.0, _upper_quartile([t / n for n, t in passes])
    b = max(0.0, statistics.median(slopes))
    return max(0.0, _upper_quartile([t - b * n for n, t in passes])), b


def _upper_quartile(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[(3 * len(ordered)) // 4]
