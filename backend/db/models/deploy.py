"""Trained policies, robot endpoints and deployments of one onto the other."""

from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, BigInteger, ForeignKey, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from backend.db.base import Base, utcnow


class DeploymentStatus(enum.StrEnum):
    """pending -> active | failed; active -> superseded (a newer push became active) | rolled_back."""

    pending = "pending"
    active = "active"
    failed = "failed"
    superseded = "superseded"
    rolled_back = "rolled_back"


class Policy(Base):
    """An exported policy: safetensors weights plus a JSON config, addressed by sha256."""

    __tablename__ = "policies"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), default="")
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="SET NULL"), index=True)
    algorithm: Mapped[str] = mapped_column(String(32), default="")
    task: Mapped[str] = mapped_column(String(32), default="")
    artifact_uri: Mapped[str] = mapped_column(String(1024))
    sha256: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(BigInteger, default=0)
    format: Mapped[str] = mapped_column(String(32), default="safetensors+json")
    config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class RobotEndpoint(Base):
    """A robot (simulated or real) reachable over the robot protocol."""

    __tablename__ = "robot_endpoints"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    url: Mapped[str] = mapped_column(String(1024))
    token: Mapped[str] = mapped_column(String(256), default="")
    task: Mapped[str | None] = mapped_column(String(32))
    status: Mapped[str] = mapped_column(String(32), default="unknown")
    last_seen_at: Mapped[datetime | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Deployment(Base):
    """One push of a policy to a robot, with its state and evaluation results."""

    __tablename__ = "deployments"

    id: Mapped[int] = mapped_column(primary_key=True)
    robot_id: Mapped[int] = mapped_column(ForeignKey("robot_endpoints.id", ondelete="CASCADE"), index=True)
    policy_id: Mapped[int] = mapped_column(ForeignKey("policies.id", ondelete="CASCADE"))
    previous_id: Mapped[int | None] = mapped_column(ForeignKey("deployments.id", ondelete="SET NULL"))
    status: Mapped[str] = mapped_column(String(16), default=DeploymentStatus.pending.value)
    error: Mapped[str | None] = mapped_column(Text)
    episodes: Mapped[int] = mapped_column(default=0)
    successes: Mapped[int] = mapped_column(default=0)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)
