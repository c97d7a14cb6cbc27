"""limit_blas_threads limits every BLAS the features can reach, whatever was imported."""

from __future__ import annotations

import subprocess
import sys


def test_limit_applies_to_numpy_and_scipy_blas_even_before_their_import() -> None:
    code = (
        "from citf_core.runtime import limit_blas_threads\n"
        "limit_blas_threads(1)\n"
        "import scipy.signal, numpy\n"
        "from threadpoolctl import threadpool_info\n"
        "blas = [i for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "assert len(blas) >= 2, blas\n"
        "assert all(i['num_threads'] == 1 for i in blas), blas\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
