"""Shared fixtures: a migrated embedded stack per test, and the same on PostgreSQL + Redis when configured."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.utils.stack import EMBEDDED, apply_env, stack_env, stack_kinds


@pytest.fixture
def dexlab_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    """A migrated embedded stack (SQLite + SQLAlchemy broker) private to this test."""
    with stack_env(EMBEDDED, tmp_path) as env:
        apply_env(monkeypatch, env)
        from backend.db import migrate

        migrate.upgrade()
        yield env


@pytest.fixture(params=stack_kinds())
def any_stack_env(request: pytest.FixtureRequest, tmp_path: Path,
                  monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    """A migrated stack: embedded, and PostgreSQL + Redis when DEXLAB_TEST_* are set."""
    with stack_env(request.param, tmp_path) as env:
        apply_env(monkeypatch, env)
        from backend.db import migrate

        migrate.upgrade()
        yield env


@pytest.fixture
def db_session(dexlab_env: dict[str, str]):  # noqa: ANN201
    """A session on the embedded test database."""
    from backend.db.engine import get_sessionmaker

    with get_sessionmaker()() as session:
        yield session


@pytest.fixture
def make_token(dexlab_env: dict[str, str]):  # noqa: ANN201
    """Factory: `make_token("write")` returns a raw token of that scope."""
    from backend.db.engine import session_scope
    from backend.db.models import Scope
    from backend.security import create_token

    def factory(scope: str = "read") -> str:
        with session_scope() as session:
            return create_token(session, scope=Scope(scope), name=f"test-{scope}")[1]

    return factory
