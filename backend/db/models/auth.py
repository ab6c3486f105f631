"""Operators and their API tokens (stored as HMAC digests, never in clear)."""

from __future__ import annotations

import enum
from datetime import datetime

from sqlalchemy import ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column, relationship

from backend.db.base import Base, utcnow


class Scope(enum.StrEnum):
    """Token scopes; each includes the ones before it."""

    read = "read"
    write = "write"
    admin = "admin"

    def allows(self, required: Scope) -> bool:
        """True when a token of this scope may do what `required` guards."""
        order = [Scope.read, Scope.write, Scope.admin]
        return order.index(self) >= order.index(required)


class Operator(Base):
    """A person (or CI system) who records demos and starts training."""

    __tablename__ = "operators"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    tokens: Mapped[list[ApiToken]] = relationship(back_populates="operator")


class ApiToken(Base):
    """A bearer token: only its digest is stored; `prefix` lets operators tell tokens apart."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    operator_id: Mapped[int | None] = mapped_column(ForeignKey("operators.id", ondelete="SET NULL"))
    name: Mapped[str] = mapped_column(String(128), default="")
    prefix: Mapped[str] = mapped_column(String(16))
    digest: Mapped[str] = mapped_column(String(64), unique=True)
    scope: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_used_at: Mapped[datetime | None]
    revoked_at: Mapped[datetime | None]
    expires_at: Mapped[datetime | None]  # short-lived tokens (teleop links); None: until revoked

    operator: Mapped[Operator | None] = relationship(back_populates="tokens")
