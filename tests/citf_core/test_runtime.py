"""Process-wide runtime settings: BLAS threads, kept freed memory, subnormal flushing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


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


def test_keep_freed_memory_stops_the_page_faults_of_repeated_large_arrays() -> None:
    """Arrays of 0.8 MB (a 30-target window's features) made and freed again and again:
    by default glibc trims the freed heap top and every round touches fresh pages; with
    freed memory kept, none. Skipped where malloc is not glibc's."""
    code = (
        "import resource, sys, numpy as np\n"
        "from citf_core.runtime import keep_freed_memory\n"
        "def faults():\n"
        "    a = np.empty(1)\n"
        "    start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "    for i in range(200):\n"
        "        parts = [np.full((30, 9, 16, 23), float(i)) for _ in range(4)]\n"
        "        a = sum(parts) + a.sum()\n"
        "        del parts\n"
        "        a = np.empty(1)\n"
        "    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start) / 200\n"
        "before = faults()\n"
        "if not keep_freed_memory():\n"
        "    sys.exit(3)\n"
        "faults()\n"
        "after = faults()\n"
        "print(before, after)\n"
        "assert before > 50 and after < 1, (before, after)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if done.returncode == 3:
        import pytest

        pytest.skip("no glibc mallopt here")
    assert done.returncode == 0, done.stderr + done.stdout


def test_flush_subnormals_holds_in_the_thread_and_in_the_tasks_it_forks(tmp_path: Path) -> None:
    code = (
        "import threading, torch\n"
        "from torch import Tensor\n"
        "from citf_core.runtime import flush_subnormals\n"
        "@torch.jit.script\n"
        "def tiny(x: Tensor) -> Tensor:\n"
        "    return x * 1e-30\n"
        "@torch.jit.script\n"
        "def forked(x: Tensor) -> Tensor:\n"
        "    return torch.jit.wait(torch.jit.fork(tiny, x))\n"
        "x = torch.tensor([1e-10])\n"
        "out = {}\n"
        "def run():\n"
        "    out['set'] = flush_subnormals()\n"
        "    out['own'], out['forked'] = float(tiny(x)), float(forked(x))\n"
        "t = threading.Thread(target=run)\n"
        "t.start(); t.join()\n"
        "assert float(tiny(x)) > 0, 'the main thread keeps subnormals'\n"
        "assert out == {'set': True, 'own': 0.0, 'forked': 0.0}, out\n"
        # torch's inter-op pool can abort the interpreter's teardown on a loaded machine
        # ("terminate called without an active exception"): the checks are done by then
        "import os; os._exit(0)\n"
    )
    script = tmp_path / "subnormals.py"  # TorchScript reads the functions' source file
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
