"""The deployment's side of the security model: compose's replicas refuse to start without
keys and read them from a mounted directory; nginx (Debian's binary, docker/nginx's
configuration) passes the key and the 401 through and does not publish /metrics."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import yaml

from service.tenants import hash_key
from tests.ops.servers import DOCKER, free_port, start_nginx, start_replica, stop, wait_ready
from tests.requires import require
from tests.service.conftest import model_dir

__all__ = ["model_dir"]  # the fixture: one untrained exported model

KEY = "deploy-test-key-" + "z" * 16


def test_compose_replicas_require_keys_from_a_mounted_directory() -> None:
    compose = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    for name in ("citf-1", "citf-2"):
        service = compose["services"][name]
        env = service["environment"]
        assert env["CITF_REQUIRE_KEYS"] == "true"
        key_dir = str(Path(env["CITF_API_KEYS_FILE"]).parent)
        assert any(v.split(":")[1] == key_dir and v.endswith(":ro") for v in service["volumes"])


def _nginx_present() -> bool:
    return shutil.which("nginx") is not None or Path("/usr/sbin/nginx").exists()


@pytest.fixture(scope="module")
def gateway(model_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    require(_nginx_present(), "the nginx binary (apt-get install nginx; .ci/run does)")
    tmp = tmp_path_factory.mktemp("auth-deploy")
    keys = json.dumps([{"name": "fleet", "sha256": hash_key(KEY)}])
    replica = start_replica(
        model_dir, "citf-k", tmp / "replica.log", CITF_API_KEYS=keys, CITF_WARMUP="false"
    )
    nginx = None
    try:
        wait_ready(replica)
        port = free_port()
        nginx = start_nginx(tmp / "nginx", port, [replica.port])
        yield f"http://127.0.0.1:{port}"
    finally:
        if nginx is not None:
            stop(nginx)
        stop(replica.proc)


def test_nginx_passes_the_key_and_its_refusal_through(gateway: str) -> None:
    r = httpx.get(f"{gateway}/v1/model", timeout=10)
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    ok = httpx.get(f"{gateway}/v1/model", headers={"Authorization": f"Bearer {KEY}"}, timeout=10)
    assert ok.status_code == 200 and ok.json()["auth"] == "keys"
    assert httpx.get(f"{gateway}/healthz", timeout=10).json()["auth"] == "keys"


def test_nginx_does_not_publish_metrics(gateway: str) -> None:
    r = httpx.get(f"{gateway}/metrics", timeout=10)
    assert r.status_code == 404 and r.json()["error"]["field"] == "path"
