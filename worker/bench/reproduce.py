"""`dexlab bench reproduce`: record demos through the gateway, train every method as Celery jobs, report.

The comparison runs on dexlab itself: the simulated headset streams the scripted expert to a real
gateway, which records the demonstrations; every (task, algorithm, seed) is a queued training run on
real workers; the report reads runs, evaluations and curves back from the database.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy import func, select

from backend.config import get_settings
from backend.db.engine import get_sessionmaker, session_scope
from backend.db.models import Dataset, Episode, EpisodeLabel, EpisodeStatus, Evaluation, Run, RunStatus, Scope
from backend.runs_service import DEMO_ALGORITHMS, create_training_run
from backend.security import create_token
from worker.bench.report import RunRecord
from worker.jobs.dispatch import send_run

DEXLAB = [sys.executable, "-m", "backend.cli"]


@dataclass
class ReproduceOptions:
    """What to run; defaults are sized for a 2-core CPU (see docs/results.md for the budget used)."""

    tasks: list[str] = field(default_factory=lambda: ["bottle"])
    algorithms: list[str] = field(default_factory=lambda: ["bc", "ppo", "sac", "bc-sac", "awac", "cl-sac"])
    seeds: list[int] = field(default_factory=lambda: [42, 97, 215])
    demos: int = 15
    ablation: list[int] = field(default_factory=lambda: [5, 10, 15, 30, 50])
    budget_steps: int = 20_000
    bc_updates: int = 3_000
    preset: str = "fast"
    overrides: dict[str, Any] = field(default_factory=dict)
    dataset_prefix: str = "repro"
    headset_rate: float = 60.0
    workers: int = 2


def dataset_name(opts: ReproduceOptions, task: str) -> str:
    """The gateway-recorded dataset of one task."""
    return f"{opts.dataset_prefix}-{task}"


def usable_demos(dataset: str) -> int:
    """Complete, success-labelled episodes of `dataset`."""
    with get_sessionmaker()() as session:
        return int(session.scalar(select(func.count()).select_from(Episode).join(Dataset).where(
            Dataset.name == dataset, Episode.status == EpisodeStatus.complete.value,
            Episode.label == EpisodeLabel.success.value)) or 0)


def record_demos(opts: ReproduceOptions, log_dir: Path, say: Callable[[str], None]) -> dict[str, dict[str, int]]:
    """Make sure each task's dataset holds enough successful gateway-recorded demos; returns counts."""
    needed = max([opts.demos, *opts.ablation]) if "bc" in opts.algorithms else opts.demos
    with session_scope() as session:
        token = create_token(session, scope=Scope.write, name="bench-reproduce")[1]
    gateway = None
    stats: dict[str, dict[str, int]] = {}
    try:
        for task in opts.tasks:
            name = dataset_name(opts, task)
            have = usable_demos(name)
            recorded = 0
            while have < needed:
                if gateway is None:
                    gateway = _spawn(["gateway"], log_dir / "gateway.log")
                    time.sleep(3.0)
                batch = needed - have + 2
                say(f"recording {batch} demos of {task} through the gateway into {name!r}")
                subprocess.run([*DEXLAB, "sim-headset", "--task", task, "--dataset", name, "--episodes",
                                str(batch), "--rate", str(opts.headset_rate), "--fast", "--token", token,
                                "--seed", str(1000 * (recorded + 1))], check=True)
                recorded += batch
                have = usable_demos(name)
            stats[task] = {"usable": have, "recorded_now": recorded}
    finally:
        if gateway is not None:
            stop_process(gateway)
    return stats


def queue_runs(opts: ReproduceOptions) -> list[tuple[int, int]]:
    """Queue the comparison and the BC ablation; returns (run id, demos used) pairs."""
    jobs: list[tuple[str, str, int, int]] = []
    for task in opts.tasks:
        for algo in opts.algorithms:
            for seed in opts.seeds:
                jobs.append((task, algo, seed, opts.demos))
        if "bc" in opts.algorithms:
            for n in opts.ablation:
                if n != opts.demos:
                    jobs.extend((task, "bc", seed, n) for seed in opts.seeds)
    queued = []
    with get_sessionmaker()() as session:
        for task, algo, seed, n in jobs:
            uses_demos = algo in DEMO_ALGORITHMS
            overrides = {**opts.overrides.get("all", {}), **opts.overrides.get(algo, {})}
            if uses_demos:
                overrides["max_demos"] = n
            run = create_training_run(session, algorithm=algo, task=task, seed=seed, preset=opts.preset,
                                      dataset=dataset_name(opts, task) if uses_demos else None,
                                      budget_steps=opts.bc_updates if algo == "bc" else opts.budget_steps,
                                      overrides=overrides, name=f"repro-{task}-{algo}-s{seed}-d{n}",
                                      created_by="bench")
            send_run(run)
            queued.append((run.id, n))
    return queued


def wait_for_runs(run_ids: list[int], on_tick: Callable[[int, int, float], None], poll: float = 5.0) -> None:
    """Block until every run finished; `on_tick(done, total, mean progress)` after each poll."""
    while True:
        with get_sessionmaker()() as session:
            rows = session.execute(select(Run.status, Run.progress).where(Run.id.in_(run_ids))).all()
        done = sum(RunStatus(s).finished for s, _ in rows)
        on_tick(done, len(run_ids), sum(p for _, p in rows) / max(1, len(rows)))
        if done == len(run_ids):
            return
        time.sleep(poll)


def collect(queued: list[tuple[int, int]], opts: ReproduceOptions) -> list[RunRecord]:
    """Read every run's final evaluation and curve back from the database."""
    records = []
    with get_sessionmaker()() as session:
        for run_id, n in queued:
            run = session.get(Run, run_id)
            ev = session.scalar(select(Evaluation).where(Evaluation.run_id == run_id, Evaluation.kind == "final"))
            wall = (run.finished_at - run.started_at).total_seconds() if run.finished_at and run.started_at else 0.0
            conv = (ev.details or {}).get("convergence", {}) if ev else {}
            records.append(RunRecord(
                task=run.task, algorithm=run.algorithm, seed=run.seed, n_demos=n, run_id=run.id, status=run.status,
                success_rate=ev.success_rate if ev else 0.0, mean_reward=ev.mean_reward if ev else 0.0,
                std_reward=ev.std_reward if ev else 0.0, n_episodes=ev.n_episodes if ev else 0,
                converged=bool(ev.converged) if ev else False, convergence_step=ev.convergence_step if ev else None,
                convergence_wall_s=ev.convergence_wall_s if ev else None, convergence_evals=conv.get("evaluations"),
                wall_s=wall, eval_every=int(run.config.get("eval_every", 0)),
                curve=(ev.details or {}).get("evaluations", []) if ev else [],
                in_comparison=run.algorithm != "bc" or n == opts.demos))
    return records


def finished_runs(opts: ReproduceOptions) -> list[tuple[int, int]]:
    """(run id, demos used) of the reproduction runs already in the database, newest per name."""
    newest: dict[str, tuple[int, int]] = {}
    with get_sessionmaker()() as session:
        for run in session.scalars(select(Run).where(Run.created_by == "bench", Run.name.like("repro-%"),
                                                     Run.task.in_(opts.tasks)).order_by(Run.id)):
            if run.algorithm in opts.algorithms and RunStatus(run.status).finished:
                newest[run.name] = (run.id, int(run.config.get("max_demos") or opts.demos))
    return sorted(newest.values())


def start_workers(count: int, log_dir: Path) -> list[subprocess.Popen[bytes]]:
    """Start `count` worker processes for the reproduction (one torch thread each)."""
    return [_spawn(["worker", "--name", f"bench-{i}@%h", "--loglevel", "WARNING"], log_dir / f"worker-{i}.log")
            for i in range(count)]


def _spawn(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    log.parent.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen([*DEXLAB, *args], stdout=open(log, "ab"), stderr=subprocess.STDOUT,  # noqa: SIM115
                            start_new_session=True, env={**os.environ, "OMP_NUM_THREADS": "1"})


def stop_process(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def log_dir() -> Path:
    """Where the reproduction's child processes write their logs."""
    return Path(get_settings().data_dir) / "bench" / "logs"
