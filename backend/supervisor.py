"""`dexlab up`: migrate, then run every service as a child process and stop them all cleanly."""

from __future__ import annotations

import ctypes
import importlib.util
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from backend.config import Settings, get_settings

PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Service:
    """A child process of `dexlab up`."""

    name: str
    argv: list[str]
    url: str = ""


def planned_services(settings: Settings, *, start_worker: bool, robot_task: str) -> list[Service]:
    """The services `dexlab up` starts, with the URLs to print."""
    from backend.tls import tls_files

    dexlab = [sys.executable, "-m", "backend.cli"]
    tls = tls_files(settings)  # https + wss (a secure context for the WebXR page) when configured
    ssl_args = ["--ssl-certfile", tls[0], "--ssl-keyfile", tls[1]] if tls else []
    http, ws = ("https", "wss") if tls else ("http", "ws")
    services = [Service("api", [sys.executable, "-m", "uvicorn", "backend.api.main:app", "--host",
                                settings.api_host, "--port", str(settings.api_port), "--log-level", "warning",
                                *ssl_args],
                        f"{http}://{settings.api_host}:{settings.api_port}/ (headset page: /teleop)")]
    if importlib.util.find_spec("gateway.server") is not None:
        services.append(Service("gateway", [*dexlab, "gateway"],
                                f"{ws}://{settings.api_host}:{settings.gateway_port}/v1/teleop"))
    if importlib.util.find_spec("worker.robot.server") is not None:
        services.append(Service("robot", [*dexlab, "robot", "--task", robot_task],
                                f"ws://{settings.api_host}:{settings.robot_port}/v1/robot"))
    if start_worker:
        services.append(Service("worker", [*dexlab, "worker", "--loglevel", "WARNING", "--quiet"]))
    return services


def _die_with_parent() -> None:
    """In the child: get SIGTERM if `dexlab up` itself dies, so no orphan outlives it."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def run_system(*, start_worker: bool = True, robot_task: str = "bottle") -> int:
    """Run until SIGINT/SIGTERM or until a child dies; returns the exit code (0 on a clean stop)."""
    from backend.db import migrate
    from backend.db.engine import check_database, get_engine, get_sessionmaker
    from worker.jobs.dispatch import send_run
    from worker.jobs.recovery import requeue_stale_runs
    from worker.preflight import check_broker, check_port_free

    settings = get_settings()
    check_database(get_engine(), schema=False)  # migrated below, once the other checks pass
    check_broker(settings.broker_url)
    check_port_free(settings.api_host, settings.api_port, "api_port")
    check_port_free(settings.api_host, settings.gateway_port, "gateway_port")
    check_port_free(settings.api_host, settings.robot_port, "robot_port")
    migrate.upgrade()
    with get_sessionmaker()() as session:
        requeue_stale_runs(session, send_run)

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    children: dict[str, subprocess.Popen[bytes]] = {}
    for service in planned_services(settings, start_worker=start_worker, robot_task=robot_task):
        children[service.name] = subprocess.Popen(service.argv, preexec_fn=_die_with_parent,
                                                  start_new_session=True)
        print(f"  {service.name:<8} {service.url or '(pid ' + str(children[service.name].pid) + ')'}", flush=True)
    print("dexlab is up; press Ctrl-C to stop.", flush=True)
    exit_code = 0
    while not stop.wait(0.5):
        dead = [name for name, proc in children.items() if proc.poll() is not None]
        if dead:
            print(f"error: service {dead[0]} exited with code {children[dead[0]].returncode}; stopping.",
                  file=sys.stderr, flush=True)
            exit_code = 1
            break
    _stop_children(children)
    print("dexlab stopped.", flush=True)
    return exit_code


def _stop_children(children: dict[str, subprocess.Popen[bytes]], grace: float = 15.0) -> None:
    for proc in children.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + grace
    for proc in children.values():
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
