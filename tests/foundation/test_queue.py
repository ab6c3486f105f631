"""A real Celery worker process on each broker: round trip, cancellation, and recovery after SIGKILL."""

from __future__ import annotations

import signal
import time
from pathlib import Path

from backend.db.engine import get_sessionmaker
from backend.db.models import Metric, RunStatus
from backend.runs_service import create_run
from tests.utils.processes import start_worker, stop_process, wait_for
from tests.utils.runs import run_finished, run_row
from worker.jobs.dispatch import send_run
from worker.jobs.runs import request_cancel


def _queue_probe(steps: int, step_seconds: float) -> int:
    with get_sessionmaker()() as session:
        run = create_run(session, kind="probe", algorithm="probe", task="none",
                         config={"steps": steps, "step_seconds": step_seconds})
        send_run(run)
        return run.id


def test_probe_round_trips_through_a_real_worker(any_stack_env: dict[str, str], tmp_path: Path) -> None:
    worker = start_worker(any_stack_env, tmp_path, "w1")
    try:
        run_id = _queue_probe(steps=5, step_seconds=0.05)
        wait_for(lambda: run_finished(run_id), timeout=60, what="probe run to finish")
        run = run_row(run_id)
        assert run.status == RunStatus.succeeded and run.progress == 1.0
        assert run.worker == "w1@test" and run.heartbeat_at is not None
        with get_sessionmaker()() as session:
            steps = sorted(m.step for m in session.query(Metric).filter_by(run_id=run_id))
        assert steps == [0, 1, 2, 3, 4]
    finally:
        assert stop_process(worker) == 0


def test_cancel_stops_a_running_run_within_five_seconds(any_stack_env: dict[str, str], tmp_path: Path) -> None:
    worker = start_worker(any_stack_env, tmp_path, "w1")
    try:
        run_id = _queue_probe(steps=600, step_seconds=0.1)
        wait_for(lambda: run_row(run_id).status == RunStatus.running, timeout=60, what="run to start")
        with get_sessionmaker()() as session:
            request_cancel(session, run_id)
        asked = time.monotonic()
        wait_for(lambda: run_finished(run_id), timeout=10, what="run to stop")
        assert time.monotonic() - asked < 5.0
        assert run_row(run_id).status == RunStatus.cancelled
    finally:
        stop_process(worker)


def test_cancel_of_a_queued_run_is_immediate(any_stack_env: dict[str, str]) -> None:
    run_id = _queue_probe(steps=5, step_seconds=0.01)
    with get_sessionmaker()() as session:
        run = request_cancel(session, run_id)
    assert run.status == RunStatus.cancelled


def test_run_of_a_killed_worker_is_picked_up_by_a_new_worker(any_stack_env: dict[str, str],
                                                              tmp_path: Path) -> None:
    first = start_worker(any_stack_env, tmp_path, "w1")
    run_id = _queue_probe(steps=30, step_seconds=0.1)
    wait_for(lambda: run_row(run_id).current_step >= 3, timeout=60, what="run to make progress")
    stop_process(first, signal.SIGKILL)
    second = start_worker(any_stack_env, tmp_path, "w2")
    try:
        wait_for(lambda: run_finished(run_id), timeout=90, what="run to finish on the second worker")
        run = run_row(run_id)
        assert run.status == RunStatus.succeeded
        assert run.worker == "w2@test" and run.attempts == 2
        with get_sessionmaker()() as session:
            steps = [m.step for m in session.query(Metric).filter_by(run_id=run_id)]
        assert sorted(steps) == list(range(30)), "metric steps were lost or duplicated"
    finally:
        stop_process(second)
