"""Headset clients against a real stack: the API (serving /teleop) and a gateway process, over ws:// or wss://.

The WebXR page runs in headless Debian Chromium with `iwer` (npm, installed by scripts/ensure-test-tools.sh
into tests/headsets/js/node_modules) injected by the test only; the C# protocol core runs under Mono
(tests/headsets/clients.py has both).
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import socket
import ssl
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from tests.api.conftest import auth, client  # noqa: F401 - fixtures shared with the API tests
from tests.browser.conftest import live_server, page_for  # noqa: F401 - and with the dashboard tests
from tests.headsets.clients import emulated_quest_page
from tests.utils.processes import REPO_ROOT, dexlab_process, stop_process, wait_for


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass(frozen=True)
class Cert:
    cert: Path
    key: Path

    def client_context(self) -> ssl.SSLContext:
        """A client context that trusts exactly this certificate."""
        return ssl.create_default_context(cafile=str(self.cert))


def make_self_signed(directory: Path, host: str = "127.0.0.1") -> Cert:
    """A self-signed certificate (EC P-256, 1 day) for `host`, written as PEM files."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, host)])
    now = dt.datetime.now(dt.UTC)
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(now - dt.timedelta(minutes=5))
            .not_valid_after(now + dt.timedelta(days=1))
            .add_extension(x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address(host)),
                                                        x509.DNSName("localhost")]), critical=False)
            .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .sign(key, hashes.SHA256()))
    paths = Cert(directory / "cert.pem", directory / "key.pem")
    paths.cert.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    paths.key.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                            serialization.NoEncryption()))
    return paths


@dataclass
class Stack:
    """URLs of a running API + gateway, the environment they share, and the certificate (wss only)."""

    api_url: str
    gateway_url: str
    env: dict[str, str]
    cert: Cert | None
    logs: Path

    def log(self, name: str) -> str:
        return (self.logs / f"{name}.log").read_text(errors="replace")


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@contextmanager
def running_gateway(env: dict[str, str], logs: Path) -> Iterator[subprocess.Popen[bytes]]:
    """`dexlab gateway --workers 1` on `DEXLAB_GATEWAY_PORT` of `env`, listening; stopped afterwards."""
    port = int(env["DEXLAB_GATEWAY_PORT"])
    gateway = dexlab_process(["gateway", "--workers", "1"], env, logs / "gateway.log")
    try:
        wait_for(lambda: _listening(port) or gateway.poll() is not None, timeout=60, what="the gateway")
        assert gateway.poll() is None, (logs / "gateway.log").read_text()
        yield gateway
    finally:
        stop_process(gateway)


@pytest.fixture
def gateway(dexlab_env: dict[str, str], tmp_path: Path) -> Iterator[Stack]:
    """A gateway alone (ws://), for clients that need no page (`api_url` is empty)."""
    port = free_port()
    env = {**dexlab_env, "DEXLAB_GATEWAY_PORT": str(port)}
    with running_gateway(env, tmp_path):
        yield Stack("", f"ws://127.0.0.1:{port}/v1/teleop", env, None, tmp_path)


@pytest.fixture(params=["ws", "wss"])
def stack(request: pytest.FixtureRequest, dexlab_env: dict[str, str], tmp_path: Path) -> Iterator[Stack]:
    """The API (uvicorn) and a gateway, both with TLS for `wss`."""
    secure = request.param == "wss"
    api_port, gw_port = free_port(), free_port()
    cert = make_self_signed(tmp_path) if secure else None
    env = {**dexlab_env, "DEXLAB_GATEWAY_PORT": str(gw_port), "DEXLAB_API_PORT": str(api_port)}
    if cert:
        env |= {"DEXLAB_TLS_CERT": str(cert.cert), "DEXLAB_TLS_KEY": str(cert.key)}
    ssl_args = ["--ssl-certfile", str(cert.cert), "--ssl-keyfile", str(cert.key)] if cert else []
    api_log = open(tmp_path / "api.log", "ab")  # noqa: SIM115 - closed after the process
    api = subprocess.Popen([sys.executable, "-m", "uvicorn", "backend.api.main:app", "--host", "127.0.0.1",
                            "--port", str(api_port), "--log-level", "warning", *ssl_args], cwd=REPO_ROOT,
                           env={**os.environ, **env}, stdout=api_log, stderr=subprocess.STDOUT,
                           start_new_session=True)
    http, ws = ("https", "wss") if secure else ("http", "ws")
    api_url = f"{http}://127.0.0.1:{api_port}"
    verify: ssl.SSLContext | bool = cert.client_context() if cert else True

    def api_up() -> bool:
        try:
            return httpx.get(api_url + "/api/v1/openapi.json", timeout=1, verify=verify).status_code == 200
        except httpx.HTTPError:
            return api.poll() is not None

    try:
        with running_gateway(env, tmp_path):
            wait_for(api_up, timeout=60, what="the API server")
            yield Stack(api_url, f"{ws}://127.0.0.1:{gw_port}/v1/teleop", env, cert, tmp_path)
    finally:
        stop_process(api)
        api_log.close()


@pytest.fixture
def chromium_page(stack: Stack) -> Iterator[object]:
    """The served page's browser: headless Chromium with an emulated Quest 3 (see tests/headsets/clients.py)."""
    with emulated_quest_page(stack.api_url, secure=stack.cert is not None) as page:
        yield page
