"""Tokens are stored hashed and verified by scope."""

from __future__ import annotations

from sqlalchemy import select

from backend.db.models import ApiToken, Scope
from backend.security import TokenRefused, check_token, create_token


def _accepted(session, raw: str | None, scope: Scope) -> bool:  # noqa: ANN001
    try:
        return check_token(session, raw, scope) is not None
    except TokenRefused:
        return False


def test_token_is_stored_only_as_digest(db_session) -> None:  # noqa: ANN001
    row, raw = create_token(db_session, scope=Scope.write, name="ci")
    db_session.commit()
    stored = db_session.scalar(select(ApiToken).where(ApiToken.id == row.id))
    assert raw not in (stored.digest, stored.prefix) and raw.startswith(stored.prefix)


def test_scope_hierarchy_is_enforced(db_session) -> None:  # noqa: ANN001
    _, read = create_token(db_session, scope=Scope.read)
    _, admin = create_token(db_session, scope=Scope.admin)
    assert _accepted(db_session, read, Scope.read)
    assert not _accepted(db_session, read, Scope.write)
    assert _accepted(db_session, admin, Scope.write)
    assert not _accepted(db_session, "dxl_not-a-token", Scope.read)
    assert not _accepted(db_session, None, Scope.read)


def test_revoked_token_is_refused(db_session) -> None:  # noqa: ANN001
    from backend.db.base import utcnow

    row, raw = create_token(db_session, scope=Scope.admin)
    row.revoked_at = utcnow()
    db_session.commit()
    assert not _accepted(db_session, raw, Scope.read)


def test_durations_take_seconds_minutes_hours_and_days() -> None:
    from datetime import timedelta

    import pytest

    from backend.security import parse_duration

    assert [parse_duration(t) for t in ("90s", "15m", "12h", "30d")] == [
        timedelta(seconds=90), timedelta(minutes=15), timedelta(hours=12), timedelta(days=30)]
    for bad in ("", "30", "d", "0d", "-1h", "1w", "1.5h", "30 days"):
        with pytest.raises(ValueError, match="duration"):
            parse_duration(bad)


def test_expired_and_revoked_tokens_are_refused_saying_why(db_session) -> None:  # noqa: ANN001
    from datetime import timedelta

    import pytest

    from backend.db.base import utcnow
    from backend.security import revoke_token

    _, live = create_token(db_session, scope=Scope.write, expires_at=utcnow() + timedelta(hours=1))
    expired_row, expired = create_token(db_session, scope=Scope.write, expires_at=utcnow() - timedelta(seconds=1))
    revoked_row, revoked = create_token(db_session, scope=Scope.write)
    assert revoke_token(db_session, token_id=revoked_row.id) is revoked_row
    assert revoke_token(db_session, token_id=10**9) is None
    db_session.commit()
    assert check_token(db_session, live, Scope.write) is not None
    for raw, reason in [(expired, "expired"), (revoked, "revoked"), ("dxl_nope", "unknown"), (None, "missing")]:
        with pytest.raises(TokenRefused) as refused:
            check_token(db_session, raw, Scope.read)
        assert refused.value.reason == reason
        if reason in ("expired", "revoked"):  # the message names the token by its prefix, never in full
            assert raw[:10] in refused.value.message and raw not in refused.value.message
        assert not _accepted(db_session, raw, Scope.read)
    assert f"id {expired_row.id}) expired at" in _refusal(db_session, expired)


def _refusal(session, raw: str) -> str:  # noqa: ANN001
    try:
        check_token(session, raw)
    except TokenRefused as refused:
        return refused.message
    return ""


def test_token_cli_creates_with_expiry_lists_without_secret_and_revokes(dexlab_env: dict[str, str]) -> None:
    import json
    from datetime import datetime

    from tests.foundation.test_cli import dexlab

    created = dexlab(["token", "create", "--scope", "write", "--name", "hl2", "--expires-in", "30d"], dexlab_env)
    assert created.returncode == 0, created.stderr
    raw = created.stdout.strip().splitlines()[-1]
    assert "expires" in created.stdout
    bad = dexlab(["token", "create", "--expires-in", "30x"], dexlab_env)
    assert bad.returncode == 2 and "--expires-in" in bad.stderr and "Traceback" not in bad.stderr
    listed = dexlab(["token", "list", "--json"], dexlab_env)
    assert listed.returncode == 0 and raw not in listed.stdout, listed.stderr
    (row,) = json.loads(listed.stdout)
    assert (row["scope"], row["name"], row["revoked"]) == ("write", "hl2", "-")
    lifetime = datetime.fromisoformat(row["expires"]) - datetime.fromisoformat(row["created"])
    assert abs(lifetime.total_seconds() - 30 * 86400) < 120
    table = dexlab(["token", "list"], dexlab_env)
    assert raw not in table.stdout and row["prefix"] in table.stdout and "expires" in table.stdout.splitlines()[0]
    revoked = dexlab(["token", "revoke", str(row["id"])], dexlab_env)
    assert revoked.returncode == 0 and "revoked" in revoked.stdout, revoked.stderr
    assert json.loads(dexlab(["token", "list", "--json"], dexlab_env).stdout)[0]["revoked"] != "-"
    missing = dexlab(["token", "revoke", "999"], dexlab_env)
    assert missing.returncode == 1 and "no token 999" in missing.stderr

    from backend.db.engine import session_scope

    with session_scope() as session:
        assert not _accepted(session, raw, Scope.write)
