"""Process-wide numeric runtime settings.

The per-frame feature kernels work on matrices of a few dozen rows: a multi-threaded BLAS
only adds hand-off cost there, and on a busy machine its spinning threads can make a
100-vehicle frame 25x slower (measured: 128 ms instead of 4.7 ms with two busy cores).
Programs that run the features (the CLI, the service, benchmarks) call this once.
"""

from __future__ import annotations

import os
from typing import Any

from threadpoolctl import threadpool_limits

_limiter: Any = None


def limit_blas_threads(n_threads: int = 1) -> None:
    """Cap numpy/scipy's BLAS and LAPACK (OpenBLAS, MKL) at ``n_threads`` threads.

    threadpoolctl can only limit libraries already loaded, and numpy and scipy each bundle
    their own OpenBLAS: both are loaded here first (a limit set before ``import numpy``
    limited nothing), and the environment variable covers any OpenBLAS loaded later.
    """
    global _limiter
    os.environ["OPENBLAS_NUM_THREADS"] = str(n_threads)  # not MKL's: torch reads that one
    import numpy  # noqa: F401  (loads numpy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's)

    _limiter = threadpool_limits(limits=n_threads, user_api="blas")
