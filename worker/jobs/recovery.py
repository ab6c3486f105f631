"""Re-queue runs whose worker died (the embedded broker never gives their messages back)."""

from __future__ import annotations

import logging
from collections.abc import Callable
from datetime import timedelta

from sqlalchemy import and_, or_, select, update
from sqlalchemy.orm import Session

from backend.config import get_settings
from backend.db.base import utcnow
from backend.db.models import Run, RunStatus

log = logging.getLogger(__name__)

SendRun = Callable[[Run], None]


def requeue_stale_runs(session: Session, send: SendRun) -> list[int]:
    """Re-queue every running run whose heartbeat stopped; returns their ids.

    Each run is flipped back to `queued` by one conditional UPDATE, so when several workers (or
    `dexlab up`) recover at once, exactly one of them re-sends the message.
    """
    settings = get_settings()
    now = utcnow()
    cutoff = now - timedelta(seconds=settings.heartbeat_timeout)
    stale = and_(Run.status == RunStatus.running.value,
                 or_(Run.heartbeat_at.is_(None), Run.heartbeat_at < cutoff))
    requeued: list[int] = []
    for run_id, worker in session.execute(select(Run.id, Run.worker).where(stale)).all():
        result = session.execute(
            update(Run).where(Run.id == run_id, stale)
            .values(status=RunStatus.queued.value, progress_message=f"re-queued: worker {worker} stopped")
            .execution_options(synchronize_session=False)
        )
        session.commit()
        if result.rowcount == 1:
            run = session.get(Run, run_id)
            send(run)
            requeued.append(run_id)
            log.warning("run %s re-queued: heartbeat of worker %s stopped", run_id, worker)
    return requeued
