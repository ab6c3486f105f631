"""docker-compose.yml stays valid and production-shaped (no Docker engine needed)."""

from __future__ import annotations

import shutil
import subprocess

import pytest
import yaml

from tests.utils.processes import REPO_ROOT

COMPOSE = REPO_ROOT / "docker-compose.yml"


def test_compose_has_every_service_with_a_healthcheck() -> None:
    spec = yaml.safe_load(COMPOSE.read_text())
    services = spec["services"]
    assert {"postgres", "redis", "api", "gateway", "worker", "robot"} <= set(services)
    for name in ("postgres", "redis", "api", "gateway", "worker", "robot"):
        assert "healthcheck" in services[name], f"{name} has no healthcheck"
    assert "ports" not in services["worker"] and "container_name" not in services["worker"], \
        "workers must be scalable with --scale worker=N"
    env = services["worker"]["environment"]
    assert env["DEXLAB_BROKER_URL"].startswith("redis://")
    assert env["DEXLAB_DATABASE_URL"].startswith("postgresql")


def _compose_command() -> list[str] | None:
    docker = shutil.which("docker")
    if docker and subprocess.run([docker, "compose", "version"], capture_output=True).returncode == 0:
        return [docker, "compose"]
    legacy = shutil.which("docker-compose")
    return [legacy] if legacy else None


@pytest.mark.skipif(_compose_command() is None, reason="no docker compose client on this machine")
def test_docker_compose_config_accepts_the_file() -> None:
    command = _compose_command()
    out = subprocess.run([*command, "-f", str(COMPOSE), "config", "-q"], capture_output=True, text=True,
                         env={"DEXLAB_SECRET_KEY": "x" * 32, "PATH": "/usr/bin:/bin:/usr/local/bin"})
    assert out.returncode == 0, out.stderr
