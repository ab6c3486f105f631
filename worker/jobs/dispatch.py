"""Send run messages to the queue (used by the API, the CLI, recovery and retries)."""

from __future__ import annotations

from backend.db.models import Run

TASK_FOR_KIND = {"train": "dexlab.train", "probe": "dexlab.train", "evaluate": "dexlab.evaluate"}


def send_run(run: Run) -> str:
    """Enqueue the task that executes `run` (after its row is committed); returns the message id."""
    from worker.celery_app import producer_app

    result = producer_app().send_task(TASK_FOR_KIND.get(run.kind, "dexlab.train"), args=[run.id])
    return result.id
