"""Demonstration data: datasets, episodes and their per-step arrays."""

from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, Index, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from backend.db.base import Base, BigIntPK, utcnow


class EpisodeStatus(enum.StrEnum):
    """Lifecycle of a recorded episode."""

    recording = "recording"
    complete = "complete"
    aborted = "aborted"


class EpisodeLabel(enum.StrEnum):
    """The operator's verdict on an episode."""

    success = "success"
    failure = "failure"
    unlabelled = "unlabelled"
    discard = "discard"


class Dataset(Base):
    """A named collection of episodes (for example the 15 demos of one task)."""

    __tablename__ = "datasets"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    task: Mapped[str | None] = mapped_column(String(32))
    description: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    episodes: Mapped[list[Episode]] = relationship(back_populates="dataset", cascade="all, delete-orphan")


class Episode(Base):
    """One demonstration: metadata here, per-step data in `episode_arrays`."""

    __tablename__ = "episodes"
    __table_args__ = (Index("ix_episodes_dataset_status_label", "dataset_id", "status", "label"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    dataset_id: Mapped[int] = mapped_column(ForeignKey("datasets.id", ondelete="CASCADE"))
    task: Mapped[str] = mapped_column(String(32))
    status: Mapped[str] = mapped_column(String(16), default=EpisodeStatus.recording.value)
    label: Mapped[str] = mapped_column(String(16), default=EpisodeLabel.unlabelled.value)
    num_steps: Mapped[int] = mapped_column(default=0)
    num_hand_frames: Mapped[int] = mapped_column(default=0)
    sim_success: Mapped[bool | None]
    operator: Mapped[str] = mapped_column(String(128), default="")
    source: Mapped[str] = mapped_column(String(32), default="gateway")
    notes: Mapped[str] = mapped_column(Text, default="")
    meta: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    ended_at: Mapped[datetime | None]

    dataset: Mapped[Dataset] = relationship(back_populates="episodes")
    arrays: Mapped[list[EpisodeArray]] = relationship(back_populates="episode", cascade="all, delete-orphan")


class EpisodeArray(Base):
    """One per-step column of an episode (e.g. `observation.state`, T x 20 float32) as raw bytes.

    Column-wise storage makes a 500k-step dataset one query of a few thousand rows instead of
    half a million, and maps one-to-one onto LeRobot's and robomimic's array keys.
    """

    __tablename__ = "episode_arrays"
    __table_args__ = (UniqueConstraint("episode_id", "name"),)

    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    episode_id: Mapped[int] = mapped_column(ForeignKey("episodes.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(64))
    dtype: Mapped[str] = mapped_column(String(16))
    shape: Mapped[list[int]] = mapped_column(JSON)
    data: Mapped[bytes] = mapped_column(LargeBinary)

    episode: Mapped[Episode] = relationship(back_populates="arrays")
