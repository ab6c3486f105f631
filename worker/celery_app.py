"""The Celery application: queues `train`, `eval`, `default`; brokers from DEXLAB_BROKER_URL."""

from __future__ import annotations

from celery import Celery
from kombu import Queue

from backend.config import Settings, get_settings

QUEUES = ("train", "eval", "default")
TASK_ROUTES = {
    "dexlab.train": {"queue": "train"},
    "dexlab.evaluate": {"queue": "eval"},
}


def broker_kind(url: str) -> str:
    """'redis', 'sqlalchemy' (embedded default) or the URL scheme for anything else."""
    scheme = url.split("://", 1)[0]
    if scheme.startswith("redis") or scheme.startswith("rediss"):
        return "redis"
    if scheme.startswith("sqla+") or scheme.startswith("sqlalchemy+"):
        return "sqlalchemy"
    return scheme


def create_celery_app(settings: Settings | None = None) -> Celery:
    """Build the Celery app for `settings` (the process-wide settings by default)."""
    settings = settings or get_settings()
    if broker_kind(settings.broker_url) == "sqlalchemy":
        _ensure_sqlite_dir(settings.broker_url.split("+", 1)[1])
    if settings.result_backend.startswith("db+sqlite"):
        _ensure_sqlite_dir(settings.result_backend.split("+", 1)[1])
    app = Celery("dexlab", broker=settings.broker_url, backend=settings.result_backend,
                 include=["worker.jobs.tasks"])
    transport_options: dict[str, object] = {}
    if broker_kind(settings.broker_url) == "redis":
        # An unacknowledged task comes back after this long: longer than any gap between checkpoints.
        transport_options["visibility_timeout"] = settings.broker_visibility_timeout
    elif broker_kind(settings.broker_url) == "sqlalchemy":
        # Passed to create_engine: wait for SQLite's write lock instead of failing under contention.
        transport_options["connect_args"] = {"timeout": 30}
    app.conf.update(
        task_queues=[Queue(name) for name in QUEUES],
        task_default_queue="default",
        task_routes=TASK_ROUTES,
        task_serializer="json",
        accept_content=["json"],
        result_serializer="json",
        task_ignore_result=True,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        worker_hijack_root_logger=False,
        broker_transport_options=transport_options,
        broker_connection_retry_on_startup=True,
        broker_connection_max_retries=3,
        worker_send_task_events=False,
        enable_utc=True,
    )
    return app


def _ensure_sqlite_dir(url: str) -> None:
    from pathlib import Path

    from sqlalchemy import make_url

    database = make_url(url).database
    if database and database != ":memory:":
        Path(database).parent.mkdir(parents=True, exist_ok=True)


_producer_apps: dict[tuple[str, str], Celery] = {}


def producer_app() -> Celery:
    """An app for sending tasks with the *current* settings (they may change within one process)."""
    settings = get_settings()
    key = (settings.broker_url, settings.result_backend)
    if key not in _producer_apps:
        _producer_apps[key] = app if (app.conf.broker_url, str(app.conf.result_backend)) == key \
            else create_celery_app(settings)
    return _producer_apps[key]


app = create_celery_app()
