"""Migrations: the models and the migrations agree, and both directions work on each database."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

from backend.db import migrate
from backend.db.engine import check_database, get_engine
from backend.db.models import Base
from backend.errors import ConfigError


def test_models_and_migrations_do_not_diverge(any_stack_env: dict[str, str]) -> None:
    engine = get_engine()
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        diff = compare_metadata(ctx, Base.metadata)
    assert diff == [], f"models differ from migrations: {diff}"


def test_upgrade_then_downgrade_to_base_and_back(any_stack_env: dict[str, str]) -> None:
    engine = get_engine()
    assert set(Base.metadata.tables) <= set(inspect(engine).get_table_names())
    migrate.downgrade("base")
    remaining = set(inspect(engine).get_table_names()) - {"alembic_version"}
    assert remaining.isdisjoint(Base.metadata.tables)
    migrate.upgrade()
    assert migrate.current_revision() is not None
    assert set(Base.metadata.tables) <= set(inspect(engine).get_table_names())


def test_an_unmigrated_database_is_refused_with_the_command_that_fixes_it(any_stack_env: dict[str, str]) -> None:
    engine = get_engine()
    check_database(engine)  # migrated by the fixture: accepted
    migrate.downgrade("base")
    with pytest.raises(ConfigError, match=r"revision none, this code needs .*dexlab db upgrade"):
        check_database(engine)
    check_database(engine, schema=False)  # reachable is all `dexlab db upgrade` needs
    migrate.upgrade()
    check_database(engine)
