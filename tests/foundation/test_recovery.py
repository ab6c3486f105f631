"""Stale-run recovery re-queues each dead run exactly once, and claiming is exclusive."""

from __future__ import annotations

from datetime import timedelta

from backend.db.base import utcnow
from backend.db.models import Run, RunStatus
from backend.runs_service import create_run
from worker.jobs.recovery import requeue_stale_runs
from worker.jobs.runs import claim_run


def _running_run(session, beat_age_s: float) -> Run:  # noqa: ANN001
    run = create_run(session, kind="probe", algorithm="probe", task="none", config={})
    run.status = RunStatus.running.value
    run.heartbeat_at = utcnow() - timedelta(seconds=beat_age_s)
    session.commit()
    return run


def test_stale_run_is_requeued_once_even_when_recovery_runs_twice(db_session) -> None:  # noqa: ANN001
    stale = _running_run(db_session, beat_age_s=60)
    fresh = _running_run(db_session, beat_age_s=0)
    sent: list[int] = []
    first = requeue_stale_runs(db_session, lambda run: sent.append(run.id))
    second = requeue_stale_runs(db_session, lambda run: sent.append(run.id))
    assert first == [stale.id] and second == [] and sent == [stale.id]
    db_session.refresh(stale)
    db_session.refresh(fresh)
    assert stale.status == RunStatus.queued and fresh.status == RunStatus.running


def test_a_run_held_by_a_live_worker_cannot_be_claimed(db_session) -> None:  # noqa: ANN001
    run = create_run(db_session, kind="probe", algorithm="probe", task="none", config={})
    assert claim_run(db_session, run.id, "a@test", None) is not None
    assert claim_run(db_session, run.id, "b@test", None) is None


def test_run_is_failed_after_too_many_attempts(db_session) -> None:  # noqa: ANN001
    run = create_run(db_session, kind="probe", algorithm="probe", task="none", config={})
    run.attempts = 3
    db_session.commit()
    assert claim_run(db_session, run.id, "a@test", None) is None
    db_session.refresh(run)
    assert run.status == RunStatus.failed and "attempts" in run.error
