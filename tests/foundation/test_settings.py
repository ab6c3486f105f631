"""Settings: defaults, masking and environment overrides."""

from __future__ import annotations

import pytest

from backend.config import Settings, mask_url_password


def test_defaults_are_embedded_and_need_no_server(monkeypatch: pytest.MonkeyPatch) -> None:
    for key in ("DEXLAB_DATABASE_URL", "DEXLAB_BROKER_URL", "DEXLAB_API_PORT"):
        monkeypatch.delenv(key, raising=False)
    settings = Settings(_env_file=None)
    assert settings.database_url.startswith("sqlite:///var/")
    assert settings.broker_url.startswith("sqla+sqlite:///var/")
    assert (settings.api_port, settings.gateway_port, settings.robot_port) == (8000, 8765, 8766)


def test_environment_overrides_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DEXLAB_API_PORT", "9001")
    monkeypatch.setenv("DEXLAB_API_URL", "http://api.example:9001/")
    settings = Settings(_env_file=None)
    assert settings.api_port == 9001
    assert settings.resolved_api_url() == "http://api.example:9001"


def test_masked_hides_secrets_and_url_passwords(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DEXLAB_DATABASE_URL", "postgresql+psycopg://dex:hunter2@db:5432/dexlab")
    monkeypatch.setenv("DEXLAB_SECRET_KEY", "very-secret")
    monkeypatch.setenv("DEXLAB_TOKEN", "dxl_abc")
    masked = Settings(_env_file=None).masked()
    assert "hunter2" not in masked["database_url"] and "dex:****@db" in masked["database_url"]
    assert masked["secret_key"] == "********" and masked["token"] == "********"


def test_mask_url_password_leaves_urls_without_password_alone() -> None:
    assert mask_url_password("redis://127.0.0.1:6379/0") == "redis://127.0.0.1:6379/0"


def test_port_out_of_range_is_rejected(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DEXLAB_GATEWAY_PORT", "70000")
    with pytest.raises(ValueError, match="TCP port"):
        Settings(_env_file=None)
