"""This worker process in the `workers` table: registration, heartbeat, periodic recovery."""

from __future__ import annotations

import logging
import os
import socket
import threading

from sqlalchemy import select, update

from backend.config import get_settings
from backend.db.base import utcnow
from backend.db.engine import get_sessionmaker
from backend.db.models import WorkerNode
from worker.jobs.dispatch import send_run
from worker.jobs.recovery import requeue_stale_runs

log = logging.getLogger(__name__)


class WorkerHeartbeat:
    """Registers the worker, beats every `heartbeat_interval`, and re-queues runs of dead workers."""

    def __init__(self, name: str, queues: list[str]) -> None:
        self.name = name
        self.queues = queues
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="dexlab-worker-heartbeat", daemon=True)

    def start(self) -> None:
        """Register (or re-register) this worker, recover stale runs once, then beat in the background."""
        with get_sessionmaker()() as session:
            node = session.scalar(select(WorkerNode).where(WorkerNode.name == self.name))
            if node is None:
                node = WorkerNode(name=self.name)
                session.add(node)
            node.host, node.pid, node.queues = socket.gethostname(), os.getpid(), ",".join(self.queues)
            node.started_at = node.last_heartbeat_at = utcnow()
            node.stopped_at = None
            session.commit()
        self._recover()
        self._thread.start()

    def stop(self) -> None:
        """Stop beating and mark the worker stopped."""
        self._stop.set()
        self._thread.join(timeout=5)
        with get_sessionmaker()() as session:
            session.execute(update(WorkerNode).where(WorkerNode.name == self.name).values(stopped_at=utcnow()))
            session.commit()

    def _recover(self) -> None:
        try:
            with get_sessionmaker()() as session:
                requeue_stale_runs(session, send_run)
        except Exception:  # noqa: BLE001 - recovery is retried on the next beat
            log.exception("stale-run recovery failed")

    def _loop(self) -> None:
        settings = get_settings()
        beats_per_recovery = max(1, int(settings.heartbeat_timeout / settings.heartbeat_interval))
        beat = 0
        while not self._stop.wait(settings.heartbeat_interval):
            beat += 1
            try:
                with get_sessionmaker()() as session:
                    session.execute(update(WorkerNode).where(WorkerNode.name == self.name)
                                    .values(last_heartbeat_at=utcnow()))
                    session.commit()
            except Exception:  # noqa: BLE001 - one missed beat is harmless
                log.warning("worker heartbeat failed", exc_info=True)
            if beat % beats_per_recovery == 0:
                self._recover()
