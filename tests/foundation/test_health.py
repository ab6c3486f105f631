"""`GET /api/v1/health` needs no token and reports database, broker and live workers."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from tests.utils.processes import start_worker, stop_process, wait_for


def _client() -> TestClient:
    from backend.api.main import create_app

    return TestClient(create_app())


def test_health_without_token_reports_database_and_broker(dexlab_env: dict[str, str]) -> None:
    body = _client().get("/api/v1/health").json()
    assert body["status"] == "ok"
    assert body["database"] == {"ok": True, "kind": "sqlite", "detail": ""}
    assert body["broker"]["ok"] and body["broker"]["kind"] == "sqlalchemy"
    assert body["workers"] == 0 and "dexlab" in body["versions"]


def test_health_counts_a_live_worker(any_stack_env: dict[str, str], tmp_path: Path) -> None:
    worker = start_worker(any_stack_env, tmp_path, "w1")
    try:
        client = _client()
        wait_for(lambda: client.get("/api/v1/health").json()["workers"] == 1, timeout=20, what="worker count")
    finally:
        stop_process(worker)
    wait_for(lambda: _client().get("/api/v1/health").json()["workers"] == 0, timeout=20,
             what="stopped worker to drop out")


def test_health_reports_unreachable_broker_as_degraded(dexlab_env: dict[str, str], monkeypatch) -> None:  # noqa: ANN001
    from backend.config import get_settings

    monkeypatch.setenv("DEXLAB_BROKER_URL", "redis://127.0.0.1:1/0")
    get_settings.cache_clear()
    body = _client().get("/api/v1/health").json()
    assert body["status"] == "degraded" and body["broker"]["ok"] is False
