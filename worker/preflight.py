"""Checks run before a process starts serving, so misconfiguration fails with one clear line."""

from __future__ import annotations

import socket

from backend.errors import ConfigError


def check_broker(url: str, timeout: float = 3.0) -> None:
    """Raise ConfigError when the broker at `url` cannot be reached."""
    from kombu import Connection

    try:
        with Connection(url, connect_timeout=timeout) as conn:
            conn.ensure_connection(max_retries=1, timeout=timeout)
    except Exception as exc:  # noqa: BLE001 - kombu raises many transport-specific errors
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError("broker_url", f"cannot reach the broker ({reason})",
                          "Start Redis or unset DEXLAB_BROKER_URL to use the embedded broker.") from exc


def declare_queues(url: str, names: list[str], attempts: int = 5) -> None:
    """Declare the queues a worker consumes before Celery does, retrying a lost creation race.

    The embedded broker (kombu's SQLAlchemy transport) creates its tables and a queue's row on first
    use; workers started together on a fresh broker race for both, and a loser stops with "table
    kombu_queue already exists" or "UNIQUE constraint failed: kombu_queue.name". Declaring here, on a
    fresh connection per attempt, finds the winner's table and rows instead.
    """
    import time

    from kombu import Connection, Queue
    from sqlalchemy.exc import IntegrityError, OperationalError

    if not url.startswith("sqla+"):
        return  # Redis declares idempotently
    for attempt in range(attempts):
        try:
            with Connection(url) as conn:
                for name in names:
                    Queue(name, channel=conn.default_channel).declare()
            return
        except (IntegrityError, OperationalError):
            if attempt == attempts - 1:
                raise
            time.sleep(0.05 * (attempt + 1))


def check_port_free(host: str, port: int, setting: str) -> None:
    """Raise ConfigError when `port` is already taken on `host`."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as exc:
            raise ConfigError(setting, f"port {port} on {host} is already in use",
                              f"Stop what listens there or set DEXLAB_{setting.upper()} to a free port.") from exc
