"""The progress channel: a running job's status, progress, metrics and heartbeat, written to the database."""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from types import TracebackType

from sqlalchemy import select, update

from backend.config import get_settings
from backend.db.base import utcnow
from backend.db.engine import get_sessionmaker
from backend.db.models import Run
from backend.store.metrics import write_points


class RunCancelled(Exception):
    """Raised inside a job when its run was asked to stop."""


class ProgressChannel:
    """Heartbeats in a background thread; progress and metrics batched from the job's thread.

    The heartbeat thread also watches `cancel_requested_at`, so `should_stop()` is a cheap flag read
    and a cancelled run notices within one heartbeat interval.
    """

    def __init__(self, run_id: int, *, flush_every: float = 2.0) -> None:
        self.run_id = run_id
        self.flush_every = flush_every
        self._interval = min(get_settings().heartbeat_interval, 1.0)
        self._stop = threading.Event()
        self._cancelled = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"run-{run_id}-heartbeat", daemon=True)
        self._pending: list[dict[str, object]] = []
        self._progress: dict[str, object] | None = None
        self._last_flush = 0.0
        self._lock = threading.Lock()

    def __enter__(self) -> ProgressChannel:
        self._thread.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.flush()

    def should_stop(self) -> bool:
        """True once the run's cancellation was requested."""
        return self._cancelled.is_set()

    def check_cancelled(self) -> None:
        """Raise RunCancelled if the run's cancellation was requested."""
        if self._cancelled.is_set():
            raise RunCancelled(f"run {self.run_id} cancelled")

    def report(self, done: int, total: int, message: str = "") -> None:
        """Record progress (`done` of `total` steps); written at most every `flush_every` seconds."""
        fraction = 0.0 if total <= 0 else min(1.0, done / total)
        with self._lock:
            self._progress = {"progress": fraction, "current_step": done, "total_steps": total,
                              "progress_message": message[:256]}
        self._maybe_flush()

    def log_metrics(self, step: int, metrics: Mapping[str, float]) -> None:
        """Queue metric points at `step` (non-finite values are dropped)."""
        now = time.time()
        with self._lock:
            for key, value in metrics.items():
                value = float(value)
                if value == value and value not in (float("inf"), float("-inf")):
                    self._pending.append({"run_id": self.run_id, "key": key[:128], "step": int(step),
                                          "wall_time": now, "value": value})
        self._maybe_flush()

    def _maybe_flush(self) -> None:
        if time.monotonic() - self._last_flush >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Write queued metrics and progress now; duplicate (run, key, step) points are ignored."""
        with self._lock:
            points, self._pending = self._pending, []
            progress, self._progress = self._progress, None
        self._last_flush = time.monotonic()
        if not points and not progress:
            return
        with get_sessionmaker()() as session:
            if points:
                write_points(session, points)
            if progress:
                session.execute(update(Run).where(Run.id == self.run_id).values(**progress))
            session.commit()

    def _beat(self) -> None:
        while not self._stop.wait(self._interval):
            try:
                with get_sessionmaker()() as session:
                    session.execute(update(Run).where(Run.id == self.run_id).values(heartbeat_at=utcnow()))
                    cancel_at = session.scalar(select(Run.cancel_requested_at).where(Run.id == self.run_id))
                    session.commit()
                if cancel_at is not None:
                    self._cancelled.set()
            except Exception:  # noqa: BLE001 - a missed beat must not kill the job; the next one retries
                continue
