"""A `dexlab gateway` subprocess on a private SQLite database, and the bare `websockets` peer (loopback only)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the benchmarks import backend and gateway from this checkout


@dataclass
class PrivateGateway:
    base_url: str  # ws://127.0.0.1:PORT
    token: str  # write scope
    proc: subprocess.Popen


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def private_gateway(workers: int = 1, prefix: str = "dexlab-bench-") -> Iterator[PrivateGateway]:
    """Migrate a fresh database, mint a write token, start the gateway and yield it; stop it on exit.

    This process's environment points at the same database afterwards, so the caller can read back
    what the gateway stored.
    """
    tmp = Path(tempfile.mkdtemp(prefix=prefix))
    port = free_port()
    env = {"DEXLAB_DATABASE_URL": f"sqlite:///{tmp}/bench.sqlite", "DEXLAB_DATA_DIR": str(tmp),
           "DEXLAB_GATEWAY_PORT": str(port), "DEXLAB_API_HOST": "127.0.0.1"}
    os.environ.update(env)
    from backend.db import migrate
    from backend.db.engine import reset_engine_cache, session_scope
    from backend.db.models import Scope
    from backend.security import create_token

    migrate.upgrade()
    with session_scope() as session:
        token = create_token(session, scope=Scope.write, name="bench")[1]
    reset_engine_cache()  # hold no SQLite connection while the gateway writes
    proc = subprocess.Popen([sys.executable, "-m", "backend.cli", "gateway", "--workers", str(workers)],
                            cwd=REPO, env=dict(os.environ),
                            stdout=open(tmp / "gateway.log", "wb"), stderr=subprocess.STDOUT)
    try:
        _wait_listening(port, proc, workers, tmp / "gateway.log")
        yield PrivateGateway(f"ws://127.0.0.1:{port}", token, proc)
    finally:
        proc.terminate()
        if proc.wait(30) != 0:
            print(f"gateway exited with {proc.returncode}", file=sys.stderr)


def _wait_listening(port: int, proc: subprocess.Popen, workers: int, log: Path) -> None:
    deadline = time.time() + 60
    while socket.socket().connect_ex(("127.0.0.1", port)) != 0:
        if time.time() > deadline or proc.poll() is not None:
            sys.exit(f"server did not start (log: {log})")
        time.sleep(0.2)
    time.sleep(1.0 if workers > 1 else 0.0)  # every worker listening, not just the first


@contextmanager
def floor_server(workers: int = 1) -> Iterator[tuple[str, subprocess.Popen]]:
    """benchmarks/floor_server.py (the bare `websockets` peer) on a free port: yields (ws URL, process)."""
    port = free_port()
    log = Path(tempfile.mkdtemp(prefix="dexlab-floor-")) / "floor.log"
    proc = subprocess.Popen([sys.executable, str(REPO / "benchmarks" / "floor_server.py"), str(port), str(workers)],
                            cwd=REPO, stdout=open(log, "wb"), stderr=subprocess.STDOUT)
    try:
        _wait_listening(port, proc, workers, log)
        yield f"ws://127.0.0.1:{port}", proc
    finally:
        proc.terminate()
        proc.wait(30)
