"""Serves the dashboard (frontend/) at `/` and the WebXR teleop page at `/teleop`."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

FRONTEND_DIR = Path(__file__).resolve().parents[2] / "frontend"


def mount_dashboard(app: FastAPI) -> None:
    """Mount `frontend/` static files and answer `/` with its index.html."""
    index = FRONTEND_DIR / "index.html"
    if (FRONTEND_DIR / "static").is_dir():
        app.mount("/static", StaticFiles(directory=FRONTEND_DIR / "static"), name="static")

    @app.get("/", include_in_schema=False, response_model=None)
    def dashboard() -> FileResponse | HTMLResponse:
        if index.is_file():
            return FileResponse(index)
        return HTMLResponse("<h1>dexlab</h1><p>API at <a href='/api/v1/docs'>/api/v1/docs</a></p>")

    @app.get("/teleop", include_in_schema=False)
    def teleop() -> HTMLResponse:
        """The headset page, told which port the gateway listens on."""
        from backend.config import get_settings

        html = (FRONTEND_DIR / "teleop.html").read_text()
        return HTMLResponse(html.replace("{{GATEWAY_PORT}}", str(get_settings().gateway_port)))
