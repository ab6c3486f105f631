"""Browser tests: a live API server on the per-test stack and headless Debian Chromium via Playwright."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

from tests.utils.processes import REPO_ROOT, stop_process, wait_for

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SCREENSHOTS = Path(os.environ.get("DEXLAB_SCREENSHOTS") or Path(tempfile.gettempdir()) / "dexlab-screenshots")
"""Where the browser tests save their screenshots: `DEXLAB_SCREENSHOTS=docs/screenshots` refreshes the
README's pictures; by default they go to a temporary folder, so a test run leaves the checkout clean."""


# tests.api fixtures (client, auth, factory) are shared by the browser tests.
from tests.api.conftest import auth, factory  # noqa: E402, F401


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture
def live_server(dexlab_env: dict[str, str], tmp_path: Path) -> Iterator[str]:
    """The API and dashboard served by uvicorn on a free port; yields its base URL."""
    port = _free_port()
    log = open(tmp_path / "api.log", "ab")  # noqa: SIM115 - closed with the process
    proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "backend.api.main:app", "--host", "127.0.0.1",
                             "--port", str(port), "--log-level", "warning"], cwd=REPO_ROOT,
                            env={**os.environ, **dexlab_env}, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    url = f"http://127.0.0.1:{port}"

    def up() -> bool:
        try:
            return httpx.get(url + "/api/v1/openapi.json", timeout=1).status_code == 200
        except httpx.HTTPError:
            return proc.poll() is not None

    wait_for(up, timeout=30, what="the API server")
    try:
        yield url
    finally:
        stop_process(proc)
        log.close()


@pytest.fixture
def page_for(live_server: str, make_token: Callable[[str], str]) -> Iterator[Callable[[str], object]]:
    """`page_for("admin")`: a Chromium page on the dashboard with a token of that scope stored."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        context = browser.new_context(viewport={"width": 1360, "height": 900}, base_url=live_server)

        def open_page(scope: str = "admin") -> object:
            raw = make_token(scope)
            context.add_init_script(f"localStorage.setItem('dexlab.token', {raw!r})")
            page = context.new_page()
            page.set_default_timeout(20_000)
            return page

        try:
            yield open_page
        finally:
            context.close()
            browser.close()


def screenshot(page: object, name: str) -> None:
    """Save a full-page screenshot to SCREENSHOTS/<name>.png."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    tmp = SCREENSHOTS / f".{name}.png"
    page.screenshot(path=str(tmp), full_page=True)
    shutil.move(tmp, SCREENSHOTS / f"{name}.png")
