"""Run Alembic migrations programmatically (used by `dexlab db ...` and `dexlab up`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from alembic import command
from alembic.config import Config

if TYPE_CHECKING:
    from sqlalchemy import Connection

REPO_ROOT = Path(__file__).resolve().parents[2]


def alembic_config(database_url: str | None = None) -> Config:
    """Alembic config pointing at `migrations/`, optionally for an explicit database URL."""
    cfg = Config(str(REPO_ROOT / "alembic.ini"))
    cfg.set_main_option("script_location", str(REPO_ROOT / "migrations"))
    if database_url:
        cfg.attributes["database_url"] = database_url
    return cfg


def upgrade(revision: str = "head", database_url: str | None = None) -> None:
    """Apply migrations up to `revision`."""
    command.upgrade(alembic_config(database_url), revision)


def downgrade(revision: str, database_url: str | None = None) -> None:
    """Revert migrations down to `revision` ("base" removes every table)."""
    command.downgrade(alembic_config(database_url), revision)


def head_revision() -> str | None:
    """The newest revision in `migrations/`: the schema this code expects."""
    from alembic.script import ScriptDirectory

    return ScriptDirectory.from_config(alembic_config()).get_current_head()


def current_revision(database_url: str | None = None) -> str | None:
    """The revision the database is at, or None when it has never been migrated."""
    from backend.db.engine import build_engine

    cfg = alembic_config(database_url)
    engine = build_engine(cfg.attributes.get("database_url") or _settings_url())
    with engine.connect() as conn:
        rev = revision_of(conn)
    engine.dispose()
    return rev


def revision_of(conn: Connection) -> str | None:
    """The revision the database behind an open connection is at (None: never migrated)."""
    from alembic.runtime.migration import MigrationContext

    return MigrationContext.configure(conn).get_current_revision()


def _settings_url() -> str:
    from backend.config import get_settings

    return get_settings().database_url
