"""Per-test dexlab environments: embedded (SQLite + SQLAlchemy broker) or PostgreSQL + Redis."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

EMBEDDED = "embedded"
SERVERS = "postgres+redis"


def stack_kinds() -> list[str]:
    """Embedded always; PostgreSQL + Redis when DEXLAB_TEST_DATABASE_URL and DEXLAB_TEST_BROKER_URL are set."""
    kinds = [EMBEDDED]
    if os.environ.get("DEXLAB_TEST_DATABASE_URL") and os.environ.get("DEXLAB_TEST_BROKER_URL"):
        kinds.append(SERVERS)
    return kinds


def apply_env(monkeypatch: pytest.MonkeyPatch, env: dict[str, str]) -> None:
    """Set `env` for this process and forget cached settings and engines."""
    from backend.config import get_settings
    from backend.db.engine import reset_engine_cache

    for key, value in env.items():
        monkeypatch.setenv(key, value)
    get_settings.cache_clear()
    reset_engine_cache()


def base_env(tmp_path: Path) -> dict[str, str]:
    """Settings shared by every test stack (fast heartbeats, a private data dir)."""
    return {
        "DEXLAB_DATA_DIR": str(tmp_path / "data"),
        "DEXLAB_SECRET_KEY": "test-secret",
        "DEXLAB_HEARTBEAT_INTERVAL": "0.5",
        "DEXLAB_HEARTBEAT_TIMEOUT": "3",
        "DEXLAB_BROKER_VISIBILITY_TIMEOUT": "5",
        # workers at the suite's priority: their 3-s heartbeats and 5-s cancels must not starve on a busy host
        "DEXLAB_WORKER_NICE": "0",
    }


@contextmanager
def stack_env(kind: str, tmp_path: Path) -> Iterator[dict[str, str]]:
    """Environment variables of a fresh, empty stack of `kind` (removed afterwards)."""
    env = base_env(tmp_path)
    if kind == EMBEDDED:
        env["DEXLAB_DATABASE_URL"] = f"sqlite:///{tmp_path}/dexlab.sqlite"
        env["DEXLAB_BROKER_URL"] = f"sqla+sqlite:///{tmp_path}/broker.sqlite"
        env["DEXLAB_RESULT_BACKEND"] = f"db+sqlite:///{tmp_path}/results.sqlite"
        yield env
        return
    with temporary_postgres_database(os.environ["DEXLAB_TEST_DATABASE_URL"]) as url:
        env["DEXLAB_DATABASE_URL"] = url
        env["DEXLAB_BROKER_URL"] = _fresh_redis_url()
        env["DEXLAB_RESULT_BACKEND"] = env["DEXLAB_BROKER_URL"]
        yield env


@contextmanager
def temporary_postgres_database(server_url: str, prefix: str = "dexlab_t") -> Iterator[str]:
    """URL of a new, empty database on the PostgreSQL server at `server_url`, dropped afterwards."""
    from sqlalchemy import create_engine, make_url, text

    server = make_url(server_url).set(drivername="postgresql+psycopg")
    name = f"{prefix}_{uuid.uuid4().hex[:12]}"
    admin = create_engine(server, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield server.set(database=name).render_as_string(hide_password=False)
    finally:
        from backend.db.engine import reset_engine_cache

        reset_engine_cache()
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


def _fresh_redis_url() -> str:
    import redis

    url = os.environ["DEXLAB_TEST_BROKER_URL"]
    redis.Redis.from_url(url).flushdb()
    return url
