"""Settings shared by every dexlab process, read from `DEXLAB_*` environment variables."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_VAR_DIR = Path("var")


class Settings(BaseSettings):
    """Effective configuration: defaults run everything embedded under `./var/`."""

    model_config = SettingsConfigDict(env_prefix="DEXLAB_", env_file=".env", extra="ignore")

    database_url: str = Field(
        default=f"sqlite:///{DEFAULT_VAR_DIR}/dexlab.sqlite",
        description="SQLAlchemy URL of the database (SQLite file by default, PostgreSQL in production).",
    )
    broker_url: str = Field(
        default=f"sqla+sqlite:///{DEFAULT_VAR_DIR}/broker.sqlite",
        description="Celery broker URL (kombu's SQLAlchemy transport on SQLite by default, Redis in production).",
    )
    result_backend: str = Field(
        default=f"db+sqlite:///{DEFAULT_VAR_DIR}/results.sqlite",
        description="Celery result backend URL.",
    )
    data_dir: Path = Field(default=DEFAULT_VAR_DIR / "data", description="Artifacts, checkpoints, exports.")
    api_host: str = Field(default="127.0.0.1", description="Address the REST API and dashboard bind to.")
    api_port: int = Field(default=8000, description="Port of the REST API and dashboard.")
    gateway_port: int = Field(default=8765, description="Port of the AR teleop gateway (WebSocket).")
    gateway_workers: int = Field(
        default=0, ge=0, le=64,
        description="Gateway processes sharing its port; 0 = one per CPU core, at most 4.",
    )
    robot_port: int = Field(default=8766, description="Port of the simulated robot endpoint (WebSocket).")
    hello_timeout: float = Field(
        default=10.0, gt=0, description="Seconds a gateway or robot connection has to send `hello` before it is closed."
    )
    api_url: str | None = Field(default=None, description="Where CLI commands find the API (default: localhost).")
    gateway_url: str | None = Field(default=None, description="Where CLI commands find the gateway.")
    token: SecretStr | None = Field(default=None, description="Bearer token CLI commands send.")
    secret_key: SecretStr = Field(
        default=SecretStr("dexlab-dev-secret-change-me"),
        description="Key for HMAC of API tokens; set a long random value in production.",
    )
    broker_visibility_timeout: int = Field(
        default=3600,
        description="Seconds before Redis re-delivers an unacknowledged task (longer than one checkpoint interval).",
    )
    heartbeat_interval: float = Field(default=2.0, description="Seconds between worker and run heartbeats.")
    heartbeat_timeout: float = Field(
        default=60.0, description="A running run whose heartbeat is older than this is re-queued."
    )
    max_run_attempts: int = Field(default=3, description="How often a run is started before it is marked failed.")
    worker_concurrency: int = Field(default=1, description="Tasks one `dexlab worker` runs at once.")
    worker_nice: int = Field(
        default=10, ge=0, le=19,
        description="Niceness a `dexlab worker` adds to itself: teleop and the API keep the CPU over training.",
    )
    cors_origins: list[str] = Field(default_factory=list, description="Allowed CORS origins (off by default).")
    tls_cert: Path | None = Field(
        default=None, description="PEM certificate (chain): serve the API over https and the gateway over wss.",
    )
    tls_key: Path | None = Field(default=None, description="PEM private key of `DEXLAB_TLS_CERT`.")

    @field_validator("api_port", "gateway_port", "robot_port")
    @classmethod
    def _port_range(cls, value: int) -> int:
        if not 0 < value < 65536:
            raise ValueError("must be a TCP port between 1 and 65535")
        return value

    def resolved_api_url(self) -> str:
        """Base URL of the API for clients (CLI, CI scripts)."""
        return (self.api_url or f"http://127.0.0.1:{self.api_port}").rstrip("/")

    def resolved_gateway_workers(self) -> int:
        """Gateway processes to run: the setting, or one per CPU core (at most 4) when it is 0."""
        return self.gateway_workers or min(os.cpu_count() or 1, 4)

    def resolved_gateway_url(self) -> str:
        """Base WebSocket URL of the gateway for clients (simulated headset)."""
        return (self.gateway_url or f"ws://127.0.0.1:{self.gateway_port}").rstrip("/")

    def masked(self) -> dict[str, str]:
        """Effective settings as strings with secrets and URL passwords masked."""
        out: dict[str, str] = {}
        for name in type(self).model_fields:
            value = getattr(self, name)
            if isinstance(value, SecretStr):
                shown = "********" if value.get_secret_value() else ""
            elif isinstance(value, str) and "://" in value:
                shown = mask_url_password(value)
            else:
                shown = "" if value is None else str(value)
            out[name] = shown
        return out


def mask_url_password(url: str) -> str:
    """Replace the password of `scheme://user:password@host` with asterisks."""
    scheme, sep, rest = url.partition("://")
    if not sep or "@" not in rest:
        return url
    creds, _, host = rest.rpartition("@")
    if ":" in creds:
        user = creds.split(":", 1)[0]
        return f"{scheme}://{user}:****@{host}"
    return url


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings (cached; tests call `get_settings.cache_clear()`).

    Raises:
        ConfigError: a `DEXLAB_*` variable holds an invalid value (named in the message).
    """
    from pydantic import ValidationError

    from backend.errors import ConfigError

    try:
        return Settings()
    except ValidationError as exc:
        err = exc.errors()[0]
        field = str(err["loc"][0]) if err.get("loc") else "?"
        raise ConfigError(field, f"invalid value ({err['msg']})", "Fix or unset the variable.") from exc
