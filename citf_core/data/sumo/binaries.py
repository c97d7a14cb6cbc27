"""Locating the SUMO binaries of the ``eclipse-sumo`` wheel and their version."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path


def sumo_home() -> Path:
    """``SUMO_HOME``: the environment's if set, else the ``sumo`` package folder."""
    if os.environ.get("SUMO_HOME"):
        return Path(os.environ["SUMO_HOME"])
    try:
        import sumo  # the 'sim' extra (eclipse-sumo)
    except ImportError as exc:
        raise RuntimeError("SUMO not found: pip install 'citf[sim]' or set SUMO_HOME") from exc
    return Path(sumo.SUMO_HOME)


def sumo_env() -> dict[str, str]:
    """The process environment with ``SUMO_HOME`` set, for SUMO subprocesses."""
    return {**os.environ, "SUMO_HOME": str(sumo_home())}


def sumo_binary(name: str) -> str:
    """Path of SUMO tool ``name`` (``sumo``, ``netconvert``) under ``SUMO_HOME/bin``."""
    candidate = sumo_home() / "bin" / name
    if candidate.exists():
        return str(candidate)
    found = shutil.which(name)
    if found is None:
        raise RuntimeError(f"SUMO tool {name!r} not found under {candidate.parent} or on PATH")
    return found


def sumo_version() -> str:
    """The first line of ``sumo --version``, e.g. ``Eclipse SUMO sumo 1.28.0``."""
    out = subprocess.run(
        [sumo_binary("sumo"), "--version"], env=sumo_env(), capture_output=True, text=True
    )
    return out.stdout.strip().splitlines()[0] if out.stdout.strip() else "unknown"
