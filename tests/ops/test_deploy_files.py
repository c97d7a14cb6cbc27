"""docker/ without Docker: what compose publishes, pinned images, the hashed lock, numba's
cache in the image, the build context."""

from __future__ import annotations

import fnmatch
import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import yaml

from tests.ops.servers import DOCKER

ROOT = DOCKER.parent
DOCKERFILE = (DOCKER / "Dockerfile").read_text()
COMPOSE = yaml.safe_load((DOCKER / "compose.yaml").read_text())
DIGEST = re.compile(r"^[\w./-]+:[\w.-]+@sha256:[0-9a-f]{64}$")


def test_compose_publishes_only_nginx_on_every_interface() -> None:
    published = {name: service.get("ports", []) for name, service in COMPOSE["services"].items()}
    assert published.pop("nginx") == ["8080:8080"]
    for name, ports in published.items():
        assert all(str(p).startswith("127.0.0.1:") for p in ports), (name, ports)
    assert published["prometheus"] and published["grafana"]


def test_grafana_needs_a_login_and_an_admin_password_from_the_environment() -> None:
    env = COMPOSE["services"]["grafana"]["environment"]
    assert env["GF_AUTH_ANONYMOUS_ENABLED"] == "false"
    assert "GF_AUTH_ANONYMOUS_ORG_ROLE" not in env
    assert env["GF_USERS_ALLOW_SIGN_UP"] == "false"
    assert env["GF_SECURITY_ADMIN_PASSWORD"].startswith("${GRAFANA_ADMIN_PASSWORD:?")


def test_every_image_is_pinned_by_tag_and_digest() -> None:
    images = [s["image"] for s in COMPOSE["services"].values() if "image" in s]
    built = [s for s in COMPOSE["services"].values() if "build" in s]
    assert all(s["image"] == "citf:0.1.0" for s in built)
    for image in images:
        assert image == "citf:0.1.0" or DIGEST.match(image), image
    (base,) = re.findall(r"^ARG PYTHON_IMAGE=(\S+)$", DOCKERFILE, re.M)
    assert DIGEST.match(base), base
    assert re.findall(r"^FROM (\S+)", DOCKERFILE, re.M) == ["${PYTHON_IMAGE}"] * 2


def _lock() -> dict[str, list[str]]:
    """Package name -> its hashes, from docker/requirements.lock."""
    text = (DOCKER / "requirements.lock").read_text().replace("\\\n", " ")
    out = {}
    for line in text.splitlines():
        if line.strip() and not line.startswith(("#", " ")):
            name, _, rest = line.partition("==")
            assert re.match(r"^[\w.+-]+ ", rest), line  # pinned to one version
            out[name.lower()] = re.findall(r"--hash=sha256:([0-9a-f]{64})", rest)
    return out


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[<>=!~\[ ;]", r, maxsplit=1)[0].lower() for r in requirements}


def test_the_image_installs_every_dependency_from_the_hashed_lock() -> None:
    lock = _lock()
    assert all(lock.values()), [n for n, h in lock.items() if not h]
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = _names(project["dependencies"] + project["optional-dependencies"]["service"])
    wanted |= _names([r for r in metadata.requires("torch") or [] if "extra ==" not in r])
    assert "torch" not in lock  # by URL and hash in the Dockerfile
    assert wanted - {"torch"} <= set(lock), wanted - {"torch"} - set(lock)
    assert "--require-hashes --no-deps -r /tmp/requirements.lock" in DOCKERFILE
    (torch,) = re.findall(r"^ARG TORCH_WHEEL=(\S+)$", DOCKERFILE, re.M)
    assert re.search(r"/torch-[\w.%]+\+?cpu-cp311-.*\.whl#sha256=[0-9a-f]{64}$", torch), torch
    assert 'pip install --no-deps "torch @ ${TORCH_WHEEL}"' in DOCKERFILE
    assert "pip install --no-deps /wheels/citf-" in DOCKERFILE and "pip check" in DOCKERFILE


def test_numba_compiles_as_the_service_user_into_a_cache_it_owns() -> None:
    (cache,) = re.findall(r"^ENV NUMBA_CACHE_DIR=(\S+)$", DOCKERFILE, re.M)
    assert f"install -d -o citf -g citf {cache}" in DOCKERFILE
    user = DOCKERFILE.index("\nUSER citf\n")
    assert DOCKERFILE.index("compile_kernels()") > user > DOCKERFILE.index("NUMBA_CACHE_DIR")


def test_numba_loads_the_kernels_compiled_into_numba_cache_dir(tmp_path: Path) -> None:
    """The image's compile step, then a service start: the second finds every kernel."""
    probe = (
        "from citf_core.features import kernels; from service import path_json; "
        "kernels.compile_kernels(); path_json.compile_renderer(); "
        "fs = [kernels.pairwise_kernel, kernels.graph_kernel, path_json._render]; "
        "print(sum(sum(f.stats.cache_hits.values()) for f in fs), "
        "sum(sum(f.stats.cache_misses.values()) for f in fs))"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [
        subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                       check=True, cwd=ROOT).stdout.split()
        for _ in range(2)
    ]  # fmt: skip
    assert any(tmp_path.rglob("*.nbi")), "nothing was written to NUMBA_CACHE_DIR"
    hits, misses = map(int, runs[1])
    assert hits == 3 and misses == 0, runs


def _ignored(patterns: list[str], path: str) -> bool:
    """Docker's rule for a path: the last matching pattern wins, ``!`` re-includes; a
    pattern matches the path or a folder above it, ``**/NAME`` a part of it anywhere."""
    parts = path.split("/")
    candidates = ["/".join(parts[: i + 1]) for i in range(len(parts))]
    ignored = False
    for pattern in patterns:
        glob = pattern.removeprefix("!")
        if glob.startswith("**/"):
            hit = any(fnmatch.fnmatch(part, glob[3:]) for part in parts)
        else:
            hit = any(fnmatch.fnmatch(c, glob) for c in candidates)
        if hit:
            ignored = not pattern.startswith("!")
    return ignored


def test_the_build_context_holds_what_the_image_copies_and_nothing_heavy() -> None:
    lines = (ROOT / ".dockerignore").read_text().splitlines()
    patterns = [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]
    heavy = [".venv", "data/x.parquet", "runs/a/last.pt", ".git/HEAD", ".pytest_cache/v",
             "citf_core/__pycache__/x.pyc", "models/other/model.ts"]  # fmt: skip
    for heavy_path in heavy:
        assert _ignored(patterns, heavy_path), heavy_path
    copied = re.findall(r"^COPY (?!--from)(?:--\S+ )*(.+) \S+$", DOCKERFILE, re.M)
    sources = [s for line in copied for s in line.split()]
    assert "docker/requirements.lock" in sources and "models/citf-default" in sources
    for source in sources:
        assert not _ignored(patterns, source), source
        assert not _ignored(patterns, f"{source}/x.py"), source
