"""API tokens: creation, hashing and verification (shared by the API and the gateway)."""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from datetime import UTC, datetime, timedelta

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


class TokenRefused(Exception):
    """Why a token is not accepted; `reason` is missing, unknown, revoked, expired or scope."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason, self.message = reason, message


def check_token(session: Session, raw_token: str | None, required: Scope = Scope.read) -> ApiToken:
    """The live token row for `raw_token` if its scope covers `required`; raises TokenRefused saying why not."""
    if not raw_token:
        raise TokenRefused("missing", "no token given")
    row = session.scalar(select(ApiToken).where(ApiToken.digest == token_digest(raw_token)))
    if row is None:
        raise TokenRefused("unknown", "unknown token")
    now = utcnow()
    if row.revoked_at is not None:
        raise TokenRefused("revoked", f"token {row.prefix}... (id {row.id}) was revoked at {_iso(row.revoked_at)}")
    if row.expires_at is not None and _aware(row.expires_at) <= now:
        raise TokenRefused("expired", f"token {row.prefix}... (id {row.id}) expired at {_iso(row.expires_at)}")
    if not Scope(row.scope).allows(required):
        raise TokenRefused("scope", f"token {row.prefix}... has scope '{row.scope}'; '{required.value}' is needed")
    last = row.last_used_at
    if last is None or (now - _aware(last)).total_seconds() > 60:
        row.last_used_at = now
    return row


def list_tokens(session: Session) -> list[ApiToken]:
    """Every token, newest first (revoked and expired ones included)."""
    return list(session.scalars(select(ApiToken).order_by(ApiToken.id.desc())))


def revoke_token(session: Session, *, token_id: int) -> ApiToken | None:
    """Revoke a token now (a second revoke keeps the first time); None when there is no such token."""
    row = session.get(ApiToken, token_id)
    if row is not None and row.revoked_at is None:
        row.revoked_at = utcnow()
    return row


_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400}


def parse_duration(text: str) -> timedelta:
    """`30d`, `12h`, `15m`, `90s` -> timedelta; ValueError for anything else (or zero)."""
    match = re.fullmatch(r"\s*(\d{1,7})\s*([smhd])\s*", text or "")
    if match is None or int(match[1]) == 0:
        raise ValueError(f"{text!r} is not a duration like 30d, 12h, 15m or 90s")
    return timedelta(seconds=int(match[1]) * _UNITS[match[2]])


def _iso(value: datetime) -> str:
    return _aware(value).isoformat(timespec="seconds")


def _aware(value: datetime) -> datetime:
    """A datetime from SQLite may be naive: it is UTC."""
    return value if value.tzinfo else value.replace(tzinfo=UTC)
