"""Creating runs: the one place the API and the CLI turn a job spec into a queued run row."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.db.models import Dataset, Episode, EpisodeLabel, EpisodeStatus, Run, RunStatus

TASKS = ("bottle", "ball", "drill")
# Job-level settings stored beside the algorithm's config (not hyper-parameters of the algorithm).
JOB_KEYS = ("max_demos", "device")
DEMO_ALGORITHMS = ("bc", "bc-sac", "cl-sac", "awac")


class JobSpecError(ValueError):
    """A job spec field is invalid; `field` names it for 422 responses and CLI errors."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def budget_field(algorithm: str) -> str:
    """The config field a job's budget sets: BC counts gradient updates, the others environment steps."""
    return "bc_updates" if algorithm == "bc" else "total_env_steps"


def apply_budget(algorithm: str, budget_steps: int, overrides: dict[str, Any]) -> None:
    """Set the budget field (`budget_field`); an override naming another value is refused instead of
    silently replaced."""
    field = budget_field(algorithm)
    if overrides.get(field, budget_steps) != budget_steps:
        raise JobSpecError("overrides", f"{field} {overrides[field]} contradicts budget_steps {budget_steps}: "
                                        "give the budget once")
    overrides[field] = budget_steps


def build_train_config(*, algorithm: str, task: str, preset: str = "fast", budget_steps: int | None = None,
                       overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The full, validated config of a training job (raises JobSpecError naming the bad field)."""
    from worker.learn.config import resolve_config

    if task not in TASKS:
        raise JobSpecError("task", f"Unknown task {task!r}. Available: {', '.join(TASKS)}")
    values = dict(overrides or {})
    job = {key: values.pop(key) for key in JOB_KEYS if key in values}
    if "max_demos" in job and (not isinstance(job["max_demos"], int) or job["max_demos"] <= 0):
        raise JobSpecError("overrides", "max_demos must be a positive integer")
    if "device" in job and job["device"] not in ("auto", "cpu", "cuda"):
        raise JobSpecError("overrides", "device must be one of auto, cpu, cuda")
    if budget_steps is not None:
        if budget_steps <= 0:
            raise JobSpecError("budget_steps", "budget_steps must be > 0")
        apply_budget(algorithm, budget_steps, values)
    try:
        return {**resolve_config(algorithm, preset, values), **job}
    except ValueError as exc:
        message = str(exc)
        field = ("algorithm" if message.startswith("Unknown algorithm")
                 else "preset" if message.startswith("Unknown preset") else "overrides")
        raise JobSpecError(field, message) from exc


def resolve_dataset(session: Session, algorithm: str, dataset: str | None) -> Dataset | None:
    """The dataset row a job trains from; demo-based algorithms need one with usable episodes."""
    if not dataset:
        if algorithm in DEMO_ALGORITHMS:
            raise JobSpecError("dataset", f"Algorithm {algorithm!r} learns from demonstrations: name a dataset")
        return None
    row = session.scalar(select(Dataset).where(Dataset.name == dataset))
    if row is None:
        raise JobSpecError("dataset", f"Unknown dataset {dataset!r}")
    if algorithm in DEMO_ALGORITHMS:
        usable = session.scalar(select(func.count()).select_from(Episode).where(
            Episode.dataset_id == row.id, Episode.status == EpisodeStatus.complete.value,
            Episode.label == EpisodeLabel.success.value))
        if not usable:
            raise JobSpecError("dataset", f"Dataset {dataset!r} has no complete, success-labelled episodes")
    return row


def create_run(session: Session, *, kind: str, algorithm: str, task: str, config: dict[str, Any],
               seed: int = 0, preset: str = "", dataset_id: int | None = None, name: str = "",
               created_by: str = "") -> Run:
    """Insert a queued run and commit it (the caller sends its message afterwards)."""
    total = config.get("bc_updates") if algorithm == "bc" else config.get("total_env_steps", config.get("steps", 0))
    run = Run(kind=kind, algorithm=algorithm, task=task, config=config, seed=seed, preset=preset,
              dataset_id=dataset_id, name=name or f"{algorithm}-{task}-s{seed}", created_by=created_by,
              status=RunStatus.queued.value, total_steps=int(total or 0))
    session.add(run)
    session.commit()
    return run


def create_training_run(session: Session, *, algorithm: str, task: str, seed: int, preset: str = "fast",
                        dataset: str | None = None, budget_steps: int | None = None,
                        overrides: dict[str, Any] | None = None, name: str = "", created_by: str = "") -> Run:
    """Validate a training job spec and insert its queued run (nothing is written when invalid)."""
    config = build_train_config(algorithm=algorithm, task=task, preset=preset, budget_steps=budget_steps,
                                overrides=overrides)
    dataset_row = resolve_dataset(session, algorithm, dataset)
    return create_run(session, kind="train", algorithm=algorithm, task=task, config=config, seed=seed,
                      preset=preset, dataset_id=dataset_row.id if dataset_row else None, name=name,
                      created_by=created_by)
