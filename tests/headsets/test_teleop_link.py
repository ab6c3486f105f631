"""Getting the page onto a headset: /teleop served with the gateway port, short-lived link tokens (API, gateway,
dashboard), and TLS settings (DEXLAB_TLS_CERT / DEXLAB_TLS_KEY) for https + wss."""

from __future__ import annotations

import asyncio
from datetime import timedelta
from pathlib import Path

import pytest

from tests.browser.conftest import screenshot
from tests.headsets.conftest import free_port, make_self_signed
from tests.utils.processes import REPO_ROOT, dexlab_process


def test_teleop_page_is_served_with_the_gateway_port_and_without_test_code(client, monkeypatch) -> None:  # noqa: ANN001
    from backend.config import get_settings

    monkeypatch.setenv("DEXLAB_GATEWAY_PORT", "9876")
    get_settings.cache_clear()
    page = client.get("/teleop")
    assert page.status_code == 200 and '<meta name="dexlab-gateway-port" content="9876">' in page.text
    assert "{{" not in page.text
    for source in [REPO_ROOT / "frontend" / "teleop.html", *(REPO_ROOT / "frontend" / "static" / "teleop").glob("*")]:
        text = source.read_text().lower()
        assert "iwer" not in text and "http://" not in text and "https://" not in text, source  # no CDN, no emulator
    assert client.get("/static/teleop/msgpack.js").status_code == 200


def test_a_link_carries_a_write_token_that_expires(client, auth) -> None:  # noqa: ANN001
    from backend.db.base import utcnow

    made = client.post("/api/v1/teleop/links", json={"base_url": "https://192.168.1.20:8000", "ttl_minutes": 30},
                       headers=auth["write"])
    assert made.status_code == 201, made.text
    link = made.json()
    assert link["url"] == f"https://192.168.1.20:8000/teleop#token={link['token']}"
    assert link["qr_svg"].lstrip().startswith("<svg")
    from datetime import datetime

    ttl = datetime.fromisoformat(link["expires_at"]) - utcnow()
    assert timedelta(minutes=29) < ttl <= timedelta(minutes=30)
    as_link = {"Authorization": f"Bearer {link['token']}"}
    assert client.get("/api/v1/datasets", headers=as_link).status_code == 200
    assert client.post("/api/v1/teleop/links", json={"base_url": "http://h:1"}, headers=as_link).status_code == 201


def test_a_link_needs_write_scope_and_an_http_address(client, auth) -> None:  # noqa: ANN001
    weak = client.post("/api/v1/teleop/links", json={"base_url": "http://h:8000"}, headers=auth["read"])
    assert weak.status_code == 403
    for bad in ("javascript:alert(1)", "https://h:8000/teleop?x=1", "ftp://h"):
        assert client.post("/api/v1/teleop/links", json={"base_url": bad}, headers=auth["write"]).status_code == 422


def test_an_expired_token_is_refused_by_the_api_and_the_gateway(client, dexlab_env) -> None:  # noqa: ANN001
    from backend.db.base import utcnow
    from backend.db.engine import session_scope
    from backend.db.models import Scope
    from backend.security import create_token
    from gateway.server import authenticate_token

    with session_scope() as session:
        _, expired = create_token(session, scope=Scope.write, expires_at=utcnow() - timedelta(seconds=1))
        _, live = create_token(session, scope=Scope.write, name="live", expires_at=utcnow() + timedelta(minutes=5))
    from gateway.errors import ProtocolError

    assert client.get("/api/v1/datasets", headers={"Authorization": f"Bearer {expired}"}).status_code == 401
    with pytest.raises(ProtocolError, match="expired"):
        asyncio.run(authenticate_token(expired))
    assert asyncio.run(authenticate_token(live)) == "live"


def test_dashboard_headset_page_shows_a_link_and_qr_that_open_the_teleop_page(page_for) -> None:  # noqa: ANN001
    page = page_for("write")
    page.goto("/#/headset")
    page.click("text=Create link")
    page.wait_for_selector("#qr svg")
    screenshot(page, "headset-link")
    url = page.input_value("#teleop-link")
    assert "/teleop#token=dxl_" in url
    page.goto(url)
    assert page.input_value("#token") == url.split("#token=")[1]
    assert "#" not in page.url  # the token leaves the address bar once stored


def test_tls_settings_must_come_in_pairs_of_readable_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from backend.config import Settings
    from backend.errors import ConfigError
    from backend.tls import server_context

    cert = make_self_signed(tmp_path)
    assert server_context(Settings()) is None
    assert server_context(Settings(tls_cert=cert.cert, tls_key=cert.key)) is not None
    for kwargs, setting in [({"tls_cert": cert.cert}, "tls_key"), ({"tls_cert": tmp_path / "none.pem",
                                                                     "tls_key": cert.key}, "tls_cert"),
                            ({"tls_cert": cert.key, "tls_key": cert.key}, "tls_cert")]:
        with pytest.raises(ConfigError) as err:
            server_context(Settings(**kwargs))
        assert err.value.setting == setting


def test_dexlab_up_serves_https_and_wss_with_a_certificate(tmp_path: Path) -> None:
    from backend.config import Settings
    from backend.supervisor import planned_services

    cert = make_self_signed(tmp_path)
    services = {s.name: s for s in planned_services(Settings(tls_cert=cert.cert, tls_key=cert.key),
                                                   start_worker=False, robot_task="bottle")}
    api = services["api"].argv
    assert api[api.index("--ssl-certfile") + 1] == str(cert.cert)
    assert api[api.index("--ssl-keyfile") + 1] == str(cert.key)
    assert services["api"].url.startswith("https://") and services["gateway"].url.startswith("wss://")


def test_gateway_with_half_a_tls_setting_fails_in_one_line(dexlab_env, tmp_path: Path) -> None:  # noqa: ANN001
    cert = make_self_signed(tmp_path)
    env = {**dexlab_env, "DEXLAB_TLS_CERT": str(cert.cert), "DEXLAB_GATEWAY_PORT": str(free_port())}
    proc = dexlab_process(["gateway", "--workers", "1"], env, tmp_path / "gateway.log")  # a busy 8765 fails first
    assert proc.wait(timeout=60) == 2
    assert (tmp_path / "gateway.log").read_text().strip().splitlines()[-1].startswith("error: DEXLAB_TLS_KEY: ")
