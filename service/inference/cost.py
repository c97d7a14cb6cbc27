"""What a forward pass costs: seconds per target, the upper quartile of the recent passes.

The inference worker feeds it every pass; admission asks it how long the model needs for
the targets ahead of a new request. A quantile, not a mean, so that the passes in which
TorchScript compiles or re-specialises for a new batch size (tens of times a typical
pass) do not hold the estimate up for the passes after them; the upper quartile, not the
median, and a short window, so that a machine slowed by other load raises the estimate
within a few passes. The first passes of a process are compiling ones (the warm-up's,
where it runs) and are left out.
"""

from __future__ import annotations

import threading
from collections import deque


class ForwardCost:
    """Upper quartile of the seconds per target of the last ``window`` passes, after the
    first ``skip``."""

    def __init__(self, window: int = 16, skip: int = 2) -> None:
        self._lock = threading.Lock()
        self._per_target: deque[float] = deque(maxlen=window)
        self._skip = skip

    def observe(self, targets: int, seconds: float) -> None:
        """One forward pass of ``targets`` rows that took ``seconds``."""
        with self._lock:
            if self._skip > 0:
                self._skip -= 1
            elif targets > 0:
                self._per_target.append(seconds / targets)

    def per_target_s(self) -> float:
        """Seconds per target; 0 before any pass counts (nothing is known to wait for)."""
        with self._lock:
            costs = sorted(self._per_target)
        return costs[(3 * len(costs)) // 4] if costs else 0.0

    def seconds(self, targets: int) -> float:
        """Model time for ``targets`` rows."""
        return max(0, targets) * self.per_target_s()
