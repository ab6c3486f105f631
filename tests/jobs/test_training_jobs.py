"""Every algorithm trains as a real Celery job on the PyBullet tasks; killed runs resume; cancel stops."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from sqlalchemy import func, select

from backend.db.engine import get_sessionmaker
from backend.db.models import Evaluation, Metric, Policy, Run, RunStatus
from backend.runs_service import create_training_run
from tests.utils.processes import start_worker, stop_process, wait_for
from tests.utils.runs import run_finished, run_row
from worker.jobs.dispatch import send_run
from worker.jobs.expert_dataset import record_expert_dataset
from worker.jobs.runs import request_cancel
from worker.learn.config import ALGORITHMS

TINY = {"hidden_sizes": [32, 32], "batch_size": 32, "eval_every": 150, "eval_episodes": 2,
        "checkpoint_every": 100, "log_every": 50, "torch_threads": 1}
OFF_POLICY = {"learning_starts": 100, "buffer_size": 10_000}
PER_ALGO = {
    "bc": {"bc_updates": 100},
    "sac": OFF_POLICY,
    "bc-sac": {**OFF_POLICY, "bc_updates": 50, "critic_warmup_updates": 20, "critic_burst_updates": 100},
    "cl-sac": {**OFF_POLICY, "bc_updates": 50, "critic_warmup_updates": 20, "critic_burst_updates": 100,
               "expert_batch_size": 32, "cl_hidden_sizes": [32, 32], "cl_dim": 16},
    "awac": {**OFF_POLICY, "offline_updates": 20},
    "ppo": {"n_steps": 100, "n_epochs": 2},
}


@pytest.fixture
def demo_dataset(dexlab_env: dict[str, str]) -> str:
    record_expert_dataset("bottle", "bottle-expert", episodes=3)
    return "bottle-expert"


def _queue(algo: str, budget: int, dataset: str, **extra: object) -> int:
    with get_sessionmaker()() as session:
        run = create_training_run(session, algorithm=algo, task="bottle", seed=1, dataset=dataset,
                                  budget_steps=budget, overrides={**TINY, **PER_ALGO[algo], **extra})
        send_run(run)
        return run.id


def test_every_algorithm_trains_end_to_end_as_a_celery_job(demo_dataset: str, dexlab_env: dict[str, str],
                                                           tmp_path: Path) -> None:
    worker = start_worker(dexlab_env, tmp_path, "trainer")
    try:
        runs = {algo: _queue(algo, 100 if algo == "bc" else 300, demo_dataset) for algo in ALGORITHMS}
        wait_for(lambda: all(run_finished(r) for r in runs.values()), timeout=600, what="all runs to finish")
    finally:
        stop_process(worker)
    with get_sessionmaker()() as session:
        for algo, run_id in runs.items():
            run = session.get(Run, run_id)
            assert run.status == RunStatus.succeeded, f"{algo}: {run.error}"
            policy = session.scalar(select(Policy).where(Policy.run_id == run_id))
            assert policy is not None and len(policy.sha256) == 64 and policy.size_bytes > 0
            evaluation = session.scalar(select(Evaluation).where(Evaluation.run_id == run_id))
            assert evaluation.n_episodes == 2 and 0.0 <= evaluation.success_rate <= 1.0
            keys = set(session.scalars(select(Metric.key).where(Metric.run_id == run_id).distinct()))
            assert "eval/success_rate" in keys
            if algo != "bc":
                assert {"charts/episodic_return", "reward/dist", "perf/env_steps_per_s"} <= keys


def test_killed_worker_run_resumes_from_checkpoint_without_duplicate_metrics(
        demo_dataset: str, dexlab_env: dict[str, str], tmp_path: Path) -> None:
    first = start_worker(dexlab_env, tmp_path, "w1")
    run_id = _queue("cl-sac", 800, demo_dataset, eval_every=400)  # checkpoints every 100 steps
    wait_for(lambda: run_row(run_id).current_step >= 300, timeout=300, what="run to pass a checkpoint")
    killed_at = run_row(run_id).current_step
    stop_process(first, signal.SIGKILL)
    second = start_worker(dexlab_env, tmp_path, "w2")
    try:
        wait_for(lambda: run_finished(run_id), timeout=600, what="resumed run to finish")
    finally:
        stop_process(second)
    run = run_row(run_id)
    assert run.status == RunStatus.succeeded, run.error
    assert run.attempts == 2 and run.worker == "w2@test"
    with get_sessionmaker()() as session:
        dupes = session.execute(select(Metric.key, Metric.step, func.count()).where(Metric.run_id == run_id)
                                .group_by(Metric.key, Metric.step).having(func.count() > 1)).all()
        assert dupes == []
        steps = sorted(session.scalars(select(Metric.step).where(Metric.run_id == run_id,
                                                                 Metric.key == "charts/episodic_return")))
    assert steps and steps[-1] <= 800
    checkpoints = sorted((tmp_path / "data" / "runs" / str(run_id) / "checkpoints").iterdir())
    assert checkpoints, "the run wrote no checkpoint"
    assert killed_at >= 100


def test_cancel_stops_a_training_run_within_five_seconds(demo_dataset: str, dexlab_env: dict[str, str],
                                                         tmp_path: Path) -> None:
    worker = start_worker(dexlab_env, tmp_path, "w1")
    try:
        run_id = _queue("sac", 50_000, demo_dataset)
        wait_for(lambda: run_row(run_id).current_step > 0, timeout=120, what="run to start stepping")
        with get_sessionmaker()() as session:
            request_cancel(session, run_id)
        asked = time.monotonic()
        wait_for(lambda: run_finished(run_id), timeout=15, what="run to stop")
        assert time.monotonic() - asked < 5.0
        assert run_row(run_id).status == RunStatus.cancelled
    finally:
        stop_process(worker)
