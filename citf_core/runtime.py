"""Process- and thread-wide numeric runtime settings.

- :func:`limit_blas_threads`: the per-frame feature kernels work on matrices of a few
  dozen rows: a multi-threaded BLAS only adds hand-off cost there, and on a busy machine
  its spinning threads stall every frame. Programs that run the features (the CLI, the
  service, benchmarks) call it once.
- :func:`keep_freed_memory`: the service's per-request arrays stop page-faulting
  (``citf serve``).
- :func:`flush_subnormals`: the service's inference thread, against slow subnormal math.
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


# glibc mallopt parameters (malloc.h) and the values keep_freed_memory sets
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
_MALLOC_SETTINGS = (
    (_M_MMAP_THRESHOLD, 32 << 20),  # below 32 MB (glibc's largest) from the heap
    (_M_TRIM_THRESHOLD, 256 << 20),  # trim the heap only past 256 MB free at its top
    (_M_TOP_PAD, 16 << 20),  # and grow it in 16 MB steps
)


def keep_freed_memory() -> bool:
    """Let glibc's malloc keep freed memory for reuse instead of handing it back at once.

    A service request allocates and frees arrays of 0.1-1 MB (a 30-target window is
    30 x 9 x 16 x 23 doubles, 0.8 MB). By default glibc serves such sizes with fresh
    ``mmap`` pages or trims them off the heap when freed, so the next request pays a page
    fault per 4 KiB touched. Here blocks below 32 MB come from the heap, which is trimmed
    only when more than 256 MB sit free at its top: the process keeps its peak heap.
    Returns False where the C library has no ``mallopt`` (not glibc), or refused a setting.
    """
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (AttributeError, OSError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    accepted = [mallopt(param, value) == 1 for param, value in _MALLOC_SETTINGS]  # each one
    return all(accepted)


def flush_subnormals() -> bool:
    """Treat subnormal floats as zero in the calling thread (x86 FTZ/DAZ) and in the
    threads it starts later, which inherit the setting: TorchScript's inter-op pool, when
    this thread is the first to fork. Inputs far from the training data can drive the
    trained CITF's LSTMs into subnormal numbers, on which the CPU is slow. Only
    numbers below float32's smallest normal (1.2e-38) become 0. Returns False where the
    CPU has no such mode.
    """
    import torch

    return bool(torch.set_flush_denormal(True))
