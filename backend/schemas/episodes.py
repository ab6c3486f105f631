"""Episodes, their labels and their per-step arrays."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from backend.db.models import EpisodeLabel
from backend.schemas.common import ORMModel


class EpisodePublic(ORMModel):
    """Episode metadata (arrays are fetched from `/episodes/{id}/steps`)."""

    id: int
    dataset_id: int
    task: str
    status: str
    label: str
    num_steps: int
    num_hand_frames: int
    sim_success: bool | None
    operator: str
    source: str
    notes: str
    started_at: datetime
    ended_at: datetime | None


class EpisodeDetail(EpisodePublic):
    """Episode metadata with its free-form `meta` and the names of its stored arrays."""

    meta: dict[str, Any]
    array_names: list[str] = []


class EpisodesPublic(ORMModel):
    """A page of episodes."""

    data: list[EpisodePublic]
    count: int


class EpisodeUpdate(BaseModel):
    """Operator edits: a label (`discard` drops it from training) and notes."""

    model_config = ConfigDict(extra="forbid")

    label: EpisodeLabel | None = None
    notes: str | None = Field(default=None, max_length=10_000)


class StepArray(BaseModel):
    """One per-step array as nested lists."""

    dtype: str
    shape: list[int]
    data: list[Any]


class EpisodeSteps(BaseModel):
    """Arrays of one episode over the step range [start, stop)."""

    episode_id: int
    num_steps: int
    start: int
    stop: int
    arrays: dict[str, StepArray]
