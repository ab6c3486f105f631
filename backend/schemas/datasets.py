"""Datasets of demonstrations."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel


class DatasetPublic(BaseModel):
    """A dataset with episode counts by label."""

    id: int
    name: str
    task: str | None
    description: str
    created_at: datetime
    episodes: int = 0
    steps: int = 0
    labels: dict[str, int] = {}


class DatasetsPublic(BaseModel):
    """A page of datasets."""

    data: list[DatasetPublic]
    count: int
