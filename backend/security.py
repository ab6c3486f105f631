"""API tokens: creation, hashing and verification (shared by the API and the gateway)."""

from __future__ import annotations

import hashlib
import hmac
import secrets
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.config import get_settings
from backend.db.base import utcnow
from backend.db.models import ApiToken, Operator, Scope

TOKEN_PREFIX = "dxl_"


def token_digest(raw_token: str) -> str:
    """HMAC-SHA256 of a token under DEXLAB_SECRET_KEY: what the database stores."""
    key = get_settings().secret_key.get_secret_value().encode()
    return hmac.new(key, raw_token.encode(), hashlib.sha256).hexdigest()


def create_token(session: Session, *, scope: Scope, name: str = "", operator: str | None = None,
                 expires_at: datetime | None = None) -> tuple[ApiToken, str]:
    """Store a new token and return (row, raw token); the raw token is shown once, never stored."""
    raw = TOKEN_PREFIX + secrets.token_urlsafe(32)
    operator_row = None
    if operator:
        operator_row = session.scalar(select(Operator).where(Operator.name == operator))
        if operator_row is None:
            operator_row = Operator(name=operator)
            session.add(operator_row)
    row = ApiToken(name=name, prefix=raw[: len(TOKEN_PREFIX) + 6], digest=token_digest(raw),
                   scope=scope.value, operator=operator_row, expires_at=expires_at)
    session.add(row)
    session.flush()
    return row, raw


def authenticate(session: Session, raw_token: str | None, required: Scope = Scope.read) -> ApiToken | None:
    """The live token row when `raw_token` is valid and its scope covers `required`, else None."""
    if not raw_token:
        return None
    row = session.scalar(select(ApiToken).where(ApiToken.digest == token_digest(raw_token)))
    if row is None or row.revoked_at is not None or not Scope(row.scope).allows(required):
        return None
    now = utcnow()
    if row.expires_at is not None and _aware(row.expires_at) <= now:
        return None
    last = row.last_used_at
    if last is None or (now - _aware(last)).total_seconds() > 60:
        row.last_used_at = now
    return row


def _aware(value):  # noqa: ANN001, ANN202 (datetime from SQLite may be naive)
    from datetime import UTC

    return value if value.tzinfo else value.replace(tzinfo=UTC)
