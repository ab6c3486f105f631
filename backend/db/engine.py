"""One SQLAlchemy engine per process, built from `DEXLAB_DATABASE_URL`, and session helpers."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from sqlalchemy import Engine, create_engine, event, make_url, text
from sqlalchemy.exc import ArgumentError, OperationalError, SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from backend.config import get_settings
from backend.errors import ConfigError


def build_engine(url: str) -> Engine:
    """Create an engine for `url`; SQLite gets WAL, foreign keys and a busy timeout."""
    try:
        parsed = make_url(url)
    except ArgumentError as exc:
        raise ConfigError(
            "database_url", f"cannot parse {url!r}", "Use e.g. sqlite:///var/dexlab.sqlite or "
            "postgresql+psycopg://user@host:5432/dbname."
        ) from exc
    if parsed.get_backend_name() == "postgresql" and parsed.drivername == "postgresql":
        parsed = parsed.set(drivername="postgresql+psycopg")
    if parsed.get_backend_name() == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(parsed, connect_args={"timeout": 30})
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    try:
        return create_engine(parsed, pool_pre_ping=True, pool_size=5, max_overflow=10)
    except (ArgumentError, ImportError, SQLAlchemyError) as exc:
        raise ConfigError("database_url", f"unsupported database URL ({exc})", "Use sqlite:// or "
                          "postgresql+psycopg://.") from exc


def _sqlite_pragmas(dbapi_connection, _record) -> None:  # noqa: ANN001 (DB-API objects)
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=30000")
    cursor.close()


def check_database(engine: Engine, schema: bool = True) -> None:
    """Raise ConfigError with a clear hint when the database cannot be reached or (``schema``) is not migrated."""
    from backend.db.migrate import head_revision, revision_of

    where = engine.url.render_as_string(hide_password=True)
    try:
        with engine.connect() as conn:
            conn.execute(text("SELECT 1"))
            revision = revision_of(conn) if schema else None
    except OperationalError as exc:
        reason = str(exc.orig).strip().splitlines()[0] if exc.orig else str(exc)
        raise ConfigError(
            "database_url", f"cannot connect to {where} ({reason})",
            "Start the database server or point DEXLAB_DATABASE_URL at a reachable one.",
        ) from exc
    if schema:
        head = head_revision()
        if revision != head:
            raise ConfigError(
                "database_url", f"{where} is at schema revision {revision or 'none'}, this code needs {head}",
                "Run `dexlab db upgrade` (`dexlab up` and `dexlab bench reproduce` do it themselves).",
            )


@lru_cache
def get_engine() -> Engine:
    """The process-wide engine for the configured database."""
    return build_engine(get_settings().database_url)


@lru_cache
def get_sessionmaker() -> sessionmaker[Session]:
    """Session factory bound to the process-wide engine."""
    return sessionmaker(bind=get_engine(), expire_on_commit=False)


@contextmanager
def session_scope() -> Iterator[Session]:
    """A session that commits on success and rolls back on error (one transaction)."""
    session = get_sessionmaker()()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def reset_engine_cache() -> None:
    """Forget the cached engine (after settings change, e.g. in tests or forked processes)."""
    if get_engine.cache_info().currsize:
        get_engine().dispose()
    get_engine.cache_clear()
    get_sessionmaker.cache_clear()
