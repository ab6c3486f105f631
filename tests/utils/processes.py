"""Start and stop real dexlab processes (workers, servers) for integration tests."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def dexlab_process(args: list[str], env: dict[str, str], log_path: Path) -> subprocess.Popen[bytes]:
    """Run `dexlab ARGS` with `env` added, output to `log_path`."""
    full_env = {**os.environ, **env, "PYTHONUNBUFFERED": "1"}
    log = open(log_path, "ab")  # noqa: SIM115 - closed by the OS when the process ends
    return subprocess.Popen([sys.executable, "-m", "backend.cli", *args], cwd=REPO_ROOT, env=full_env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def start_worker(env: dict[str, str], log_dir: Path, name: str) -> subprocess.Popen[bytes]:
    """Start `dexlab worker` and wait until it has registered its heartbeat."""
    proc = dexlab_process(["worker", "--name", f"{name}@test", "--loglevel", "INFO"], env,
                          log_dir / f"{name}.log")
    wait_for(lambda: _worker_registered(f"{name}@test") or proc.poll() is not None, timeout=60,
             what=f"worker {name} to start")
    if proc.poll() is not None:
        raise RuntimeError(f"worker {name} exited: {(log_dir / f'{name}.log').read_text()[-2000:]}")
    return proc


def _worker_registered(name: str) -> bool:
    from sqlalchemy import select

    from backend.db.engine import get_sessionmaker
    from backend.db.models import WorkerNode

    with get_sessionmaker()() as session:
        node = session.scalar(select(WorkerNode).where(WorkerNode.name == name))
        return node is not None and node.stopped_at is None


def stop_process(proc: subprocess.Popen[bytes], sig: int = signal.SIGTERM, timeout: float = 20) -> int:
    """Signal the process (its whole group) and wait for it; SIGKILL if it does not stop."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode


def wait_for(predicate: Callable[[], bool], *, timeout: float, what: str, interval: float = 0.2) -> None:
    """Poll `predicate` until true; fail with `what` after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout}s waiting for {what}")
