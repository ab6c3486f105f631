"""Migrations: the models and the migrations agree, and both directions work on each database."""

from __future__ import annotations

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

from backend.db import migrate
from backend.db.engine import get_engine
from backend.db.models import Base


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
