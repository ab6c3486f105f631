"""`dexlab up` brings every service up and stops them all on SIGTERM, leaving no orphans."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
from pathlib import Path

import httpx

from tests.utils.processes import dexlab_process, wait_for


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_up_serves_health_with_one_worker_and_stops_cleanly(dexlab_env: dict[str, str], tmp_path: Path) -> None:
    ports = {"DEXLAB_API_PORT": _free_port(), "DEXLAB_GATEWAY_PORT": _free_port(), "DEXLAB_ROBOT_PORT": _free_port()}
    env = {**dexlab_env, **{k: str(v) for k, v in ports.items()}}
    up = dexlab_process(["up"], env, tmp_path / "up.log")
    url = f"http://127.0.0.1:{ports['DEXLAB_API_PORT']}/api/v1/health"

    def healthy() -> bool:
        try:
            body = httpx.get(url, timeout=2).json()
        except (httpx.HTTPError, ValueError):
            return False
        return body["database"]["ok"] and body["broker"]["ok"] and body["workers"] == 1

    try:
        wait_for(healthy, timeout=90, what="dexlab up to be healthy")
        children = _children(up.pid)
        assert len(children) >= 2
    finally:
        up.send_signal(signal.SIGTERM)
        code = up.wait(timeout=60)
    output = (tmp_path / "up.log").read_text()
    assert code == 0, output[-3000:]
    wait_for(lambda: not any(_alive(pid) for pid in children), timeout=10, what="children to exit")
    assert_only_our_output(output)
    assert "dexlab is up" in output and "gateway listening on" in output and "dexlab stopped." in output


THIRD_PARTY_NOISE = ["argv[0]=", "pybullet build time", "SecurityWarning", "superuser privileges", "[config]",
                     "-------------- ", ".> app:", "[queues]", "Nodes: ", "Warm shutdown"]


def assert_only_our_output(output: str) -> None:
    """No pybullet start-up lines, no Celery banner or root warning in a command's output."""
    found = [noise for noise in THIRD_PARTY_NOISE if noise in output]
    assert not found, f"third-party noise {found} in:\n{output[-3000:]}"


def test_quiet_worker_keeps_its_log_lines_without_celery_noise(dexlab_env: dict[str, str], tmp_path: Path) -> None:
    """`dexlab worker --quiet` (what `dexlab up` runs): log lines yes; banner, root warning, shutdown notice no."""
    log = tmp_path / "worker.log"
    worker = dexlab_process(["worker", "--quiet", "--loglevel", "INFO", "--name", "quiet@test"], dexlab_env, log)
    try:
        wait_for(lambda: "ready." in log.read_text() or worker.poll() is not None, timeout=60, what="worker ready")
    finally:
        worker.send_signal(signal.SIGTERM)
        code = worker.wait(timeout=60)
    output = log.read_text()
    assert code == 0 and "quiet@test ready." in output and "INFO/MainProcess" in output, output
    assert_only_our_output(output)
