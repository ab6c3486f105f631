"""`GET /api/v1/health`: database, broker and live workers (the one route without a token)."""

from __future__ import annotations

import platform
from datetime import timedelta
from importlib.metadata import version

from fastapi import APIRouter
from pydantic import BaseModel
from sqlalchemy import func, select, text

from backend.config import get_settings
from backend.db.base import utcnow
from backend.db.engine import get_engine, get_sessionmaker
from backend.db.models import WorkerNode

router = APIRouter(tags=["health"])


class ComponentHealth(BaseModel):
    """State of one dependency."""

    ok: bool
    kind: str
    detail: str = ""


class Health(BaseModel):
    """Overall health; `status` is "ok" only when database and broker are reachable."""

    status: str
    database: ComponentHealth
    broker: ComponentHealth
    workers: int
    versions: dict[str, str]


@router.get("/health", response_model=Health)
def health() -> Health:
    """Report whether the database and broker answer, and how many workers beat recently."""
    database = _database_health()
    broker = _broker_health()
    workers = _live_workers() if database.ok else 0
    status = "ok" if database.ok and broker.ok else "degraded"
    versions = {name: version(name) for name in ("dexlab", "fastapi", "sqlalchemy", "celery")}
    versions["python"] = platform.python_version()
    return Health(status=status, database=database, broker=broker, workers=workers, versions=versions)


def _database_health() -> ComponentHealth:
    engine = get_engine()
    try:
        with engine.connect() as conn:
            conn.execute(text("SELECT 1"))
        return ComponentHealth(ok=True, kind=engine.dialect.name)
    except Exception as exc:  # noqa: BLE001 - health reports, never raises
        return ComponentHealth(ok=False, kind=engine.dialect.name, detail=str(exc).splitlines()[0][:200])


def _broker_health() -> ComponentHealth:
    from kombu import Connection

    from worker.celery_app import broker_kind

    url = get_settings().broker_url
    try:
        with Connection(url, connect_timeout=2) as conn:
            conn.ensure_connection(max_retries=1, timeout=2)
        return ComponentHealth(ok=True, kind=broker_kind(url))
    except Exception as exc:  # noqa: BLE001 - health reports, never raises
        return ComponentHealth(ok=False, kind=broker_kind(url), detail=str(exc).splitlines()[0][:200])


def _live_workers() -> int:
    settings = get_settings()
    cutoff = utcnow() - timedelta(seconds=max(3 * settings.heartbeat_interval, 5.0))
    with get_sessionmaker()() as session:
        return int(session.scalar(select(func.count()).select_from(WorkerNode)
                                  .where(WorkerNode.stopped_at.is_(None), WorkerNode.last_heartbeat_at >= cutoff))
                   or 0)
