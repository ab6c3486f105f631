"""API tokens as admins see them: never the secret, except once in the answer to its creation."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from backend.security import parse_duration


class TokenCreate(BaseModel):
    """A new token; `expires_in` like `30d`, `12h`, `15m`, `90s` (none: valid until revoked)."""

    model_config = ConfigDict(extra="forbid")

    scope: Literal["read", "write", "admin"] = "read"
    name: str = Field(default="", max_length=128)
    operator: str | None = Field(default=None, min_length=1, max_length=128)
    expires_in: str | None = Field(default=None, max_length=16, examples=["30d"])

    @field_validator("expires_in")
    @classmethod
    def _duration(cls, value: str | None) -> str | None:
        if value is not None:
            parse_duration(value)
        return value


class TokenPublic(BaseModel):
    """One token: its id, scope and lifetime; `prefix` tells tokens apart, the secret is never shown."""

    id: int
    name: str
    prefix: str
    scope: str
    operator: str | None = None
    created_at: datetime
    last_used_at: datetime | None
    expires_at: datetime | None
    revoked_at: datetime | None


class TokenCreated(TokenPublic):
    """The created token, with its secret (shown this once)."""

    token: str


class TokensPublic(BaseModel):
    """Every token, newest first."""

    data: list[TokenPublic]
    count: int
