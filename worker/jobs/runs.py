"""Atomic state transitions of a run row (safe with several workers and redelivered messages)."""

from __future__ import annotations

from datetime import datetime, timedelta

from sqlalchemy import and_, or_, update
from sqlalchemy.orm import Session

from backend.config import get_settings
from backend.db.base import utcnow
from backend.db.models import Run, RunStatus


def claim_run(session: Session, run_id: int, worker: str, task_id: str | None) -> Run | None:
    """Mark the run running on `worker` if it is queued or its last worker's heartbeat stopped.

    Returns the run, or None when another live worker holds it, it finished, or it was cancelled.
    """
    settings = get_settings()
    now = utcnow()
    cutoff = now - timedelta(seconds=settings.heartbeat_timeout)
    result = session.execute(
        update(Run)
        .where(
            Run.id == run_id,
            Run.cancel_requested_at.is_(None),
            or_(Run.status == RunStatus.queued.value,
                and_(Run.status == RunStatus.running.value,
                     or_(Run.heartbeat_at.is_(None), Run.heartbeat_at < cutoff))),
        )
        .values(status=RunStatus.running.value, worker=worker, celery_task_id=task_id,
                attempts=Run.attempts + 1, heartbeat_at=now, started_at=now, error=None,
                progress_message="started")
        .execution_options(synchronize_session=False)
    )
    session.commit()
    if result.rowcount != 1:
        _cancel_if_requested(session, run_id)
        return None
    run = session.get(Run, run_id)
    session.refresh(run)
    if run.attempts > settings.max_run_attempts:
        finish_run(session, run_id, RunStatus.failed,
                   error=f"gave up after {settings.max_run_attempts} attempts (workers kept dying)")
        return None
    return run


def _cancel_if_requested(session: Session, run_id: int) -> None:
    session.execute(
        update(Run).where(Run.id == run_id, Run.status == RunStatus.queued.value,
                          Run.cancel_requested_at.is_not(None))
        .values(status=RunStatus.cancelled.value, finished_at=utcnow(), progress_message="cancelled")
    )
    session.commit()


def finish_run(session: Session, run_id: int, status: RunStatus, *, error: str | None = None,
               message: str | None = None) -> None:
    """Move a run to a terminal state (only from a non-terminal one)."""
    values: dict[str, object] = {"status": status.value, "finished_at": utcnow(), "error": error,
                                 "progress_message": message or status.value}
    if status == RunStatus.succeeded:
        values["progress"] = 1.0
    session.execute(
        update(Run).where(Run.id == run_id,
                          Run.status.in_([RunStatus.queued.value, RunStatus.running.value]))
        .values(**values)
    )
    session.commit()


def request_cancel(session: Session, run_id: int) -> Run | None:
    """Ask a run to stop: a queued run is cancelled now, a running one within seconds by its worker."""
    run = session.get(Run, run_id)
    if run is None:
        return None
    if RunStatus(run.status).finished:
        return run
    now = utcnow()
    session.execute(update(Run).where(Run.id == run_id).values(cancel_requested_at=now))
    session.execute(
        update(Run).where(Run.id == run_id, Run.status == RunStatus.queued.value)
        .values(status=RunStatus.cancelled.value, finished_at=now, progress_message="cancelled")
    )
    session.commit()
    session.refresh(run)
    return run


def heartbeat_age(run: Run, now: datetime | None = None) -> float | None:
    """Seconds since the run's last heartbeat, or None if it never had one."""
    if run.heartbeat_at is None:
        return None
    beat = run.heartbeat_at if run.heartbeat_at.tzinfo else run.heartbeat_at.replace(tzinfo=(now or utcnow()).tzinfo)
    return ((now or utcnow()) - beat).total_seconds()
