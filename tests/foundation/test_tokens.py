"""Tokens are stored hashed and verified by scope."""

from __future__ import annotations

from sqlalchemy import select

from backend.db.models import ApiToken, Scope
from backend.security import authenticate, create_token


def test_token_is_stored_only_as_digest(db_session) -> None:  # noqa: ANN001
    row, raw = create_token(db_session, scope=Scope.write, name="ci")
    db_session.commit()
    stored = db_session.scalar(select(ApiToken).where(ApiToken.id == row.id))
    assert raw not in (stored.digest, stored.prefix) and raw.startswith(stored.prefix)


def test_scope_hierarchy_is_enforced(db_session) -> None:  # noqa: ANN001
    _, read = create_token(db_session, scope=Scope.read)
    _, admin = create_token(db_session, scope=Scope.admin)
    assert authenticate(db_session, read, Scope.read) is not None
    assert authenticate(db_session, read, Scope.write) is None
    assert authenticate(db_session, admin, Scope.write) is not None
    assert authenticate(db_session, "dxl_not-a-token", Scope.read) is None
    assert authenticate(db_session, None, Scope.read) is None


def test_revoked_token_is_refused(db_session) -> None:  # noqa: ANN001
    from backend.db.base import utcnow

    row, raw = create_token(db_session, scope=Scope.admin)
    row.revoked_at = utcnow()
    db_session.commit()
    assert authenticate(db_session, raw, Scope.read) is None
