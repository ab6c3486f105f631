"""Training runs: the job spec that creates them and what the API shows of them."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from backend.schemas.common import ORMModel

Task = Literal["bottle", "ball", "drill"]
TASKS: tuple[str, ...] = ("bottle", "ball", "drill")


class RunCreate(BaseModel):
    """A job spec: one run per seed (`seeds` wins over `seed`)."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["train", "probe"] = "train"
    algorithm: str = Field(min_length=1, max_length=32)
    task: Task
    dataset: str | None = Field(default=None, max_length=128, description="Dataset name (demonstrations).")
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    seeds: list[Annotated[int, Field(ge=0, le=2**31 - 1)]] | None = Field(default=None, min_length=1, max_length=32)
    preset: str = Field(default="fast", max_length=32)
    budget_steps: int | None = Field(default=None, ge=1, le=100_000_000)
    overrides: dict[str, Any] = Field(default_factory=dict)
    name: str = Field(default="", max_length=100)

    @field_validator("seeds")
    @classmethod
    def _distinct(cls, seeds: list[int] | None) -> list[int] | None:
        if seeds is not None and len(set(seeds)) != len(seeds):
            raise ValueError("seeds must be distinct")
        return seeds

    def seed_list(self) -> list[int]:
        """The seeds to start, one run each."""
        return list(self.seeds) if self.seeds is not None else [self.seed]


class RunPublic(ORMModel):
    """A run as listed: status, progress and its best evaluated success rate."""

    id: int
    name: str
    kind: str
    algorithm: str
    task: str
    preset: str
    seed: int
    dataset_id: int | None
    status: str
    progress: float
    progress_message: str
    current_step: int
    total_steps: int
    attempts: int
    worker: str | None
    error: str | None
    created_by: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    cancel_requested_at: datetime | None
    best_success: float | None = None


class RunDetail(RunPublic):
    """A run with its full resolved config."""

    config: dict[str, Any]


class RunsPublic(BaseModel):
    """A page of runs."""

    data: list[RunPublic]
    count: int


RunSort = Literal["id", "-id", "created_at", "-created_at", "status", "-status", "algorithm", "-algorithm",
                  "task", "-task", "seed", "-seed", "progress", "-progress", "best_success", "-best_success",
                  "name", "-name"]
