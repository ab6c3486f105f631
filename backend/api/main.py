"""The FastAPI application: REST API under /api/v1 and the dashboard at /."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from backend.api.errors import ErrorResponse, install_error_handlers
from backend.api.router import api_router
from backend.config import get_settings


def create_app() -> FastAPI:
    """Build the app (routers, error schema, CORS only when origins are configured)."""
    app = FastAPI(title="dexlab", version="0.1.0", openapi_url="/api/v1/openapi.json",
                  docs_url="/api/v1/docs", redoc_url=None,
                  responses={401: {"model": ErrorResponse}, 422: {"model": ErrorResponse}})
    install_error_handlers(app)
    app.include_router(api_router, prefix="/api/v1")
    origins = get_settings().cors_origins
    if origins:
        app.add_middleware(CORSMiddleware, allow_origins=origins, allow_methods=["*"], allow_headers=["*"])
    from backend.api.dashboard import mount_dashboard

    mount_dashboard(app)
    return app


app = create_app()
