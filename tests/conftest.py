"""Shared fixtures: a migrated embedded stack per test, and the same on PostgreSQL + Redis when configured."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.utils.stack import EMBEDDED, apply_env, stack_env, stack_kinds


@pytest.fixture(scope="session")
def migrated_sqlite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A SQLite database migrated to head once per session; each embedded stack starts from a copy of it."""
    from backend.db import migrate

    path = tmp_path_factory.mktemp("migrated") / "dexlab.sqlite"
    migrate.upgrade(database_url=f"sqlite:///{path}")
    from backend.db.engine import reset_engine_cache

    reset_engine_cache()
    return path


def _migrate(kind: str, env: dict[str, str], template: Path) -> None:
    """Bring the fresh stack's database to head: a copy of the template for SQLite, Alembic otherwise."""
    if kind == EMBEDDED:
        shutil.copyfile(template, env["DEXLAB_DATABASE_URL"].removeprefix("sqlite:///"))
        return
    from backend.db import migrate

    migrate.upgrade()


@pytest.fixture
def dexlab_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, migrated_sqlite: Path) -> Iterator[dict[str, str]]:
    """A migrated embedded stack (SQLite + SQLAlchemy broker) private to this test."""
    with stack_env(EMBEDDED, tmp_path) as env:
        _migrate(EMBEDDED, env, migrated_sqlite)
        apply_env(monkeypatch, env)
        yield env


@pytest.fixture(params=stack_kinds())
def any_stack_env(request: pytest.FixtureRequest, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                  migrated_sqlite: Path) -> Iterator[dict[str, str]]:
    """A migrated stack: embedded, and PostgreSQL + Redis when DEXLAB_TEST_* are set."""
    with stack_env(request.param, tmp_path) as env:
        apply_env(monkeypatch, env)
        _migrate(request.param, env, migrated_sqlite)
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
