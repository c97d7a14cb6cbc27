"""Real processes for the operations tests: ``citf serve`` replicas, nginx, Prometheus.

nginx and Prometheus run from Debian's binaries with the files of ``docker/``, rendered
with loopback addresses and free ports (the only difference from compose).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import httpx
import numpy as np
import pandas as pd
import yaml

DOCKER = Path(__file__).resolve().parents[2] / "docker"
NGINX_TEMPLATE = DOCKER / "nginx" / "templates" / "citf.conf.template"
NGINX_UPSTREAMS = DOCKER / "nginx" / "citf" / "upstreams.conf"
PROMETHEUS_CONFIG = DOCKER / "prometheus" / "prometheus.yml"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(ok: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if ok():
                return
        except (httpx.TransportError, ValueError, KeyError):
            pass
        time.sleep(0.1)
    raise TimeoutError(f"{what} not ready after {timeout_s} s")


@dataclass
class Replica:
    name: str
    port: int
    proc: subprocess.Popen[bytes]

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"


def start_replica(model_dir: Path, name: str, log: Path, **env: str) -> Replica:
    """``citf serve`` on a free loopback port, answering with ``X-Replica: name``."""
    port = free_port()
    full_env = {
        **os.environ,
        "CITF_TORCH_THREADS": "1",
        "CITF_LOG_LEVEL": "warning",
        "CITF_REPLICA_NAME": name,
        **env,
    }
    cmd = [sys.executable, "-m", "citf_cli", "serve", "--model", str(model_dir)]
    with log.open("wb") as f:
        proc = subprocess.Popen([*cmd, "--port", str(port)], env=full_env, stdout=f, stderr=f)
    return Replica(name, port, proc)


def wait_ready(replica: Replica, timeout_s: float = 60.0) -> None:
    def ready() -> bool:
        if replica.proc.poll() is not None:
            raise RuntimeError(f"replica {replica.name} exited with {replica.proc.returncode}")
        return httpx.get(f"{replica.url}/readyz", timeout=1).status_code == 200

    wait_until(ready, timeout_s, f"replica {replica.name}")


def stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def render_nginx(prefix: Path, listen_port: int, replica_ports: list[int]) -> Path:
    """docker/nginx's template and upstream list with loopback ports; the main config.

    The template is rendered as the nginx image's envsubst does (only the variables it is
    given); the compose upstream line is repeated once per local replica with the same
    parameters. The main file only adds what the image's nginx.conf has: pid, logs, temp
    paths, ``include conf.d/*.conf``.
    """
    conf = prefix / "conf"
    (conf / "conf.d").mkdir(parents=True)
    (conf / "citf").mkdir()
    text = NGINX_TEMPLATE.read_text().replace("${NGINX_PORT}", str(listen_port))
    (conf / "conf.d" / "citf.conf").write_text(text)
    lines = [
        ln for ln in NGINX_UPSTREAMS.read_text().splitlines() if ln.strip().startswith("server")
    ]
    params = re.sub(r"^\s*server\s+\S+", "", lines[0])
    servers = [f"server 127.0.0.1:{p}{params}" for p in replica_ports]
    (conf / "citf" / "upstreams.conf").write_text("\n".join(servers) + "\n")
    tmp = prefix / "tmp"
    main = f"""
worker_processes 1;
pid {prefix}/nginx.pid;
error_log {prefix}/error.log warn;
events {{ worker_connections 1024; }}
http {{
    access_log {prefix}/access.log;
    client_body_temp_path {tmp}/body;
    proxy_temp_path {tmp}/proxy;
    fastcgi_temp_path {tmp}/fastcgi;
    uwsgi_temp_path {tmp}/uwsgi;
    scgi_temp_path {tmp}/scgi;
    include conf.d/*.conf;
}}
"""
    tmp.mkdir()
    (conf / "nginx.conf").write_text(main)
    return conf / "nginx.conf"


def start_nginx(
    prefix: Path, listen_port: int, replica_ports: list[int]
) -> subprocess.Popen[bytes]:
    nginx = shutil.which("nginx") or "/usr/sbin/nginx"
    main = render_nginx(prefix, listen_port, replica_ports)
    cmd = [nginx, "-p", str(prefix), "-c", str(main), "-g", "daemon off;"]
    check = subprocess.run([*cmd[:-2], "-t"], capture_output=True, text=True)
    if check.returncode != 0:
        raise RuntimeError(f"nginx -t failed: {check.stderr}")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_until(
        lambda: (
            httpx.get(f"http://127.0.0.1:{listen_port}/nginx-health", timeout=1).status_code == 200
        ),
        10,
        "nginx",
    )
    return proc


def render_prometheus(prefix: Path, targets: list[str], interval_s: float) -> Path:
    """docker/prometheus's config with a short interval; its file_sd targets, local."""
    config = yaml.safe_load(PROMETHEUS_CONFIG.read_text())
    interval = f"{round(interval_s * 1e3)}ms"
    config["global"]["scrape_interval"] = config["global"]["evaluation_interval"] = interval
    # Only the replicas: the compose file's self-scrape would hit whatever has port 9090.
    config["scrape_configs"] = [j for j in config["scrape_configs"] if j["job_name"] == "citf"]
    out = prefix / "prometheus.yml"
    out.write_text(yaml.safe_dump(config))
    (prefix / "targets").mkdir()
    groups = [{"targets": targets, "labels": {"service": "citf"}}]
    (prefix / "targets" / "citf.yml").write_text(yaml.safe_dump(groups))
    return out


def start_prometheus(
    prefix: Path, targets: list[str], interval_s: float = 0.5
) -> tuple[subprocess.Popen[bytes], str]:
    config = render_prometheus(prefix, targets, interval_s)
    port = free_port()
    cmd = [
        shutil.which("prometheus") or "/usr/bin/prometheus",
        f"--config.file={config}",
        f"--storage.tsdb.path={prefix / 'data'}",
        f"--web.listen-address=127.0.0.1:{port}",
    ]
    with (prefix / "prometheus.log").open("wb") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=log)
    url = f"http://127.0.0.1:{port}"

    def ready() -> bool:
        if proc.poll() is not None:
            log = (prefix / "prometheus.log").read_text()[-2000:]
            raise RuntimeError(f"prometheus exited: {log}")
        return httpx.get(f"{url}/-/ready", timeout=1).status_code == 200

    wait_until(ready, 30, "prometheus")
    return proc, url


def write_recording(path: Path, seconds: float = 12.0, lanes: int = 3, per_lane: int = 2) -> Path:
    """A canonical table: one recording, vehicles at constant speed in straight lanes, 10 Hz."""
    t = np.round(np.arange(0.0, seconds + 1e-9, 0.1), 3)
    rows = []
    for lane in range(lanes):
        for k in range(per_lane):
            vid = lane * per_lane + k + 1
            v = 18.0 + 2.0 * lane + 0.5 * k
            for ti in t:
                rows.append(("synthetic-1", ti, vid, 30.0 * k + v * ti, 3.6 * lane, v, 0.0,
                             0.0, 0.0, 0.0, 4.5, 1.8, lane + 1, "car"))  # fmt: skip
    columns = ["recording", "t", "vehicle_id", "x", "y", "vx", "vy", "ax", "ay", "heading",
               "length", "width", "lane_id", "vehicle_class"]  # fmt: skip
    df = pd.DataFrame(rows, columns=columns)
    df["lane_id"] = df["lane_id"].astype("Int64")
    df.to_parquet(path, index=False)
    return path
