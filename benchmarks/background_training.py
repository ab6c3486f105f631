"""Training jobs running beside a benchmark: real `dexlab worker` processes, each executing one SAC run.

Used by the headset round trip to measure teleop while training runs on the same host, as an operator
recording next to `dexlab up`'s worker would. The runs train from scratch (SAC needs no demos) with a budget
far longer than the measurement, and are cancelled when it ends.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from private_gateway import REPO

BUDGET_STEPS = 10_000_000
"""Env steps per run: never reached during a measurement."""


@dataclass
class TrainingLoad:
    run_ids: list[int]
    workers: list[subprocess.Popen]

    def steps(self) -> list[int]:
        """Each run's current step (how far training got)."""
        from backend.db.engine import session_scope
        from backend.db.models import Run

        with session_scope() as session:
            return [int(session.get(Run, run_id).current_step or 0) for run_id in self.run_ids]


def use_private_broker(tmp: Path) -> None:
    """Point this process (and the workers it starts) at a broker and result backend under `tmp`."""
    os.environ["DEXLAB_BROKER_URL"] = f"sqla+sqlite:///{tmp}/broker.sqlite"
    os.environ["DEXLAB_RESULT_BACKEND"] = f"db+sqlite:///{tmp}/results.sqlite"
    from backend.config import get_settings

    get_settings.cache_clear()


@contextmanager
def background_training(n: int, log_dir: Path, task: str = "bottle", nice: int = 0) -> Iterator[TrainingLoad]:
    """Start `n` workers and `n` SAC runs; yield once every run is training; cancel and stop them on exit.

    The database is the one this process's settings name (a private gateway's); the broker is made private.
    `nice` lowers the workers' CPU priority beyond what `dexlab worker` sets for itself (0: as it runs).
    """
    use_private_broker(log_dir)
    from backend.db.engine import reset_engine_cache, session_scope
    from backend.db.models import Run
    from backend.runs_service import create_training_run
    from worker.jobs.dispatch import send_run
    from worker.jobs.runs import request_cancel

    workers = [subprocess.Popen([sys.executable, "-m", "backend.cli", "worker", "-Q", "train", "-c", "1",
                                 "-n", f"bench-train-{i}@%h", "--loglevel", "WARNING"], cwd=REPO,
                                env=dict(os.environ), stdout=open(log_dir / f"worker-{i}.log", "wb"),
                                stderr=subprocess.STDOUT, preexec_fn=lambda: os.nice(nice)) for i in range(n)]
    with session_scope() as session:
        runs = [create_training_run(session, algorithm="sac", task=task, seed=i, budget_steps=BUDGET_STEPS,
                                    name=f"background-{i}") for i in range(n)]
        for run in runs:
            send_run(run)
        load = TrainingLoad([run.id for run in runs], workers)
    reset_engine_cache()
    try:
        deadline = time.monotonic() + 180
        while min(load.steps(), default=1) == 0:
            if time.monotonic() > deadline or any(w.poll() is not None for w in workers):
                sys.exit(f"background training did not start (logs: {log_dir}/worker-*.log)")
            time.sleep(1.0)
        yield load
    finally:
        with session_scope() as session:
            for run_id in load.run_ids:
                request_cancel(session, run_id)
        with session_scope() as session:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and any(
                    session.get(Run, run_id).status == "running" for run_id in load.run_ids):
                session.expire_all()
                time.sleep(0.5)
        for worker in workers:
            worker.terminate()
        for worker in workers:
            worker.wait(30)
