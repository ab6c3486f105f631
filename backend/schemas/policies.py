"""Exported policies."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel

from backend.schemas.common import ORMModel


class PolicyPublic(ORMModel):
    """A policy as listed."""

    id: int
    name: str
    run_id: int | None
    algorithm: str
    task: str
    sha256: str
    size_bytes: int
    format: str
    created_at: datetime


class PolicyDetail(PolicyPublic):
    """A policy with its JSON config."""

    config: dict[str, Any]


class PoliciesPublic(BaseModel):
    """A page of policies."""

    data: list[PolicyPublic]
    count: int
