"""Creating runs: the one place the API and the CLI turn a job spec into a queued run row."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from backend.db.models import Run, RunStatus


def create_run(session: Session, *, kind: str, algorithm: str, task: str, config: dict[str, Any],
               seed: int = 0, preset: str = "", dataset_id: int | None = None, name: str = "",
               created_by: str = "") -> Run:
    """Insert a queued run and commit it (the caller sends its message afterwards)."""
    run = Run(kind=kind, algorithm=algorithm, task=task, config=config, seed=seed, preset=preset,
              dataset_id=dataset_id, name=name or f"{algorithm}-{task}-s{seed}", created_by=created_by,
              status=RunStatus.queued.value, total_steps=int(config.get("total_env_steps", config.get("steps", 0))))
    session.add(run)
    session.commit()
    return run
