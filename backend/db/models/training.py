"""Training: runs, their metric streams, evaluations and the workers that execute them."""

from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, BigInteger, Float, ForeignKey, Index, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from backend.db.base import Base, BigIntPK, utcnow


class RunStatus(enum.StrEnum):
    """queued -> running -> succeeded | failed | cancelled."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"

    @property
    def finished(self) -> bool:
        """True for the terminal states."""
        return self in (RunStatus.succeeded, RunStatus.failed, RunStatus.cancelled)


class Run(Base):
    """One training job: what to train, and where it stands."""

    __tablename__ = "runs"
    __table_args__ = (Index("ix_runs_status_heartbeat", "status", "heartbeat_at"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), default="")
    kind: Mapped[str] = mapped_column(String(16), default="train")
    algorithm: Mapped[str] = mapped_column(String(32))
    task: Mapped[str] = mapped_column(String(32))
    preset: Mapped[str] = mapped_column(String(32), default="fast")
    config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    dataset_id: Mapped[int | None] = mapped_column(ForeignKey("datasets.id", ondelete="SET NULL"))
    seed: Mapped[int] = mapped_column(default=0)
    status: Mapped[str] = mapped_column(String(16), default=RunStatus.queued.value, index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    progress_message: Mapped[str] = mapped_column(String(256), default="")
    current_step: Mapped[int] = mapped_column(BigInteger, default=0)
    total_steps: Mapped[int] = mapped_column(BigInteger, default=0)
    attempts: Mapped[int] = mapped_column(default=0)
    worker: Mapped[str | None] = mapped_column(String(256))
    celery_task_id: Mapped[str | None] = mapped_column(String(64))
    error: Mapped[str | None] = mapped_column(Text)
    created_by: Mapped[str] = mapped_column(String(128), default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    heartbeat_at: Mapped[datetime | None]
    cancel_requested_at: Mapped[datetime | None]

    metrics: Mapped[list[Metric]] = relationship(back_populates="run", cascade="all, delete-orphan")
    evaluations: Mapped[list[Evaluation]] = relationship(back_populates="run", cascade="all, delete-orphan")


class Metric(Base):
    """One point of one metric stream; (run, key, step) is unique so a resumed run cannot duplicate."""

    __tablename__ = "metrics"
    __table_args__ = (UniqueConstraint("run_id", "key", "step"),)

    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    key: Mapped[str] = mapped_column(String(128))
    step: Mapped[int] = mapped_column(BigInteger)
    wall_time: Mapped[float] = mapped_column(Float)
    value: Mapped[float] = mapped_column(Float)

    run: Mapped[Run] = relationship(back_populates="metrics")


class MetricRollup(Base):
    """Aggregate of one metric key over a block of `ROLLUP_BLOCK` steps, kept in step with `metrics`.

    A 1,000,000-point curve is about 1,000 blocks, so the dashboard downsamples it (with exact min and
    max per bucket) without reading every point.
    """

    __tablename__ = "metric_rollups"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    key: Mapped[str] = mapped_column(String(128), primary_key=True)
    block: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    first_step: Mapped[int] = mapped_column(BigInteger)
    first_wall_time: Mapped[float] = mapped_column(Float)
    count: Mapped[int] = mapped_column(BigInteger)
    total: Mapped[float] = mapped_column(Float)
    min_value: Mapped[float] = mapped_column(Float)
    max_value: Mapped[float] = mapped_column(Float)


ROLLUP_BLOCK = 1024
"""Steps per rollup block."""


class Evaluation(Base):
    """Deterministic-policy evaluation over N seeded episodes: the figures CI reads."""

    __tablename__ = "evaluations"

    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    policy_id: Mapped[int | None] = mapped_column(ForeignKey("policies.id", ondelete="SET NULL"))
    kind: Mapped[str] = mapped_column(String(16), default="final")
    step: Mapped[int] = mapped_column(BigInteger, default=0)
    n_episodes: Mapped[int] = mapped_column(default=0)
    seed: Mapped[int] = mapped_column(default=0)
    success_rate: Mapped[float] = mapped_column(Float, default=0.0)
    success_ci_low: Mapped[float] = mapped_column(Float, default=0.0)
    success_ci_high: Mapped[float] = mapped_column(Float, default=0.0)
    mean_reward: Mapped[float] = mapped_column(Float, default=0.0)
    std_reward: Mapped[float] = mapped_column(Float, default=0.0)
    collision_rate: Mapped[float] = mapped_column(Float, default=0.0)
    contact_rate: Mapped[float] = mapped_column(Float, default=0.0)
    converged: Mapped[bool] = mapped_column(default=False)
    convergence_step: Mapped[int | None] = mapped_column(BigInteger)
    convergence_wall_s: Mapped[float | None] = mapped_column(Float)
    details: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    run: Mapped[Run | None] = relationship(back_populates="evaluations")


class WorkerNode(Base):
    """A live (or once-live) Celery worker and its heartbeat."""

    __tablename__ = "workers"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(256), unique=True)
    host: Mapped[str] = mapped_column(String(256), default="")
    pid: Mapped[int] = mapped_column(default=0)
    queues: Mapped[str] = mapped_column(String(256), default="")
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_heartbeat_at: Mapped[datetime] = mapped_column(default=utcnow)
    stopped_at: Mapped[datetime | None]
