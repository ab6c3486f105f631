"""Celery task bodies: pass run ids, re-read the row, and exit early when the run is not ours."""

from __future__ import annotations

import logging
import traceback

from celery import Task, signals

from backend.db.engine import get_sessionmaker
from backend.db.models import Run, RunStatus
from worker.celery_app import app
from worker.jobs.node import WorkerHeartbeat
from worker.jobs.progress import ProgressChannel, RunCancelled
from worker.jobs.runs import claim_run, finish_run

log = logging.getLogger(__name__)
_heartbeat: WorkerHeartbeat | None = None


@signals.worker_ready.connect
def _on_worker_ready(sender, **_kwargs) -> None:  # noqa: ANN001 (Celery consumer)
    global _heartbeat
    queues = [q.name for q in sender.task_consumer.queues] if sender and sender.task_consumer else []
    _heartbeat = WorkerHeartbeat(sender.hostname if sender else "worker", queues)
    _heartbeat.start()


@signals.worker_shutdown.connect
def _on_worker_shutdown(**_kwargs) -> None:
    if _heartbeat is not None:
        _heartbeat.stop()


@app.task(name="dexlab.ping")
def ping() -> str:
    """Round-trip check of broker and worker."""
    return "pong"


@app.task(name="dexlab.train", bind=True, acks_late=True, reject_on_worker_lost=True)
def train(self: Task, run_id: int) -> str:
    """Execute a training (or probe) run to a terminal state."""
    return _execute(self, run_id)


@app.task(name="dexlab.evaluate", bind=True, acks_late=True, reject_on_worker_lost=True)
def evaluate(self: Task, run_id: int) -> str:
    """Execute an evaluation run to a terminal state."""
    return _execute(self, run_id)


def _execute(task: Task, run_id: int) -> str:
    worker = task.request.hostname or "worker"
    with get_sessionmaker()() as session:
        run = claim_run(session, run_id, worker, task.request.id)
        if run is None:
            log.info("run %s not claimed (finished, cancelled or held by a live worker)", run_id)
            return "skipped"
        try:
            with ProgressChannel(run_id) as channel:
                result = _body(run)(run, channel)
        except RunCancelled:
            finish_run(session, run_id, RunStatus.cancelled, message="cancelled")
            return RunStatus.cancelled.value
        except Exception as exc:  # noqa: BLE001 - any job error marks the run failed, with its reason
            log.exception("run %s failed", run_id)
            finish_run(session, run_id, RunStatus.failed, error=f"{type(exc).__name__}: {exc}\n"
                       + "".join(traceback.format_exception(exc)[-6:]))
            return RunStatus.failed.value
        finish_run(session, run_id, RunStatus.succeeded, message=_summary(result))
        return RunStatus.succeeded.value


def _body(run: Run):  # noqa: ANN202 - returns a job function
    if run.kind == "probe":
        from worker.jobs.probe import run_probe

        return run_probe
    if run.kind == "evaluate":
        from worker.jobs.evaluation import run_evaluation

        return run_evaluation
    from worker.jobs.training import run_training_job

    return run_training_job


def _summary(result: object) -> str:
    if isinstance(result, dict):
        return ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in result.items())[:256]
    return "succeeded"
