"""HTTP client the CLI uses to talk to a running API (URL and token from the settings)."""

from __future__ import annotations

from typing import Any

import httpx

from backend.config import get_settings
from backend.errors import ConfigError


class ApiClient:
    """Thin wrapper over httpx with the configured base URL and bearer token."""

    def __init__(self, base_url: str | None = None, token: str | None = None, timeout: float = 30.0) -> None:
        settings = get_settings()
        self.base_url = (base_url or settings.resolved_api_url()) + "/api/v1"
        raw = token or (settings.token.get_secret_value() if settings.token else None)
        headers = {"Authorization": f"Bearer {raw}"} if raw else {}
        self._http = httpx.Client(base_url=self.base_url, headers=headers, timeout=timeout)

    def request(self, method: str, path: str, **kwargs: Any) -> Any:
        """Send a request; raises ConfigError if the API is unreachable, RuntimeError on an error reply."""
        try:
            response = self._http.request(method, path, **kwargs)
        except httpx.TransportError as exc:
            raise ConfigError("api_url", f"cannot reach the API at {self.base_url} ({exc})",
                              "Start it with `dexlab up` or set DEXLAB_API_URL.") from exc
        if response.status_code >= 400:
            try:
                error = response.json()["error"]
                message = f"{error['code']}: {error['message']}"
            except (ValueError, KeyError, TypeError):
                message = response.text[:200]
            raise RuntimeError(f"API {method} {path} answered {response.status_code}: {message}")
        if response.headers.get("content-type", "").startswith("application/json"):
            return response.json()
        return response.content

    def get(self, path: str, **kwargs: Any) -> Any:
        """GET `path` under /api/v1."""
        return self.request("GET", path, **kwargs)

    def post(self, path: str, **kwargs: Any) -> Any:
        """POST `path` under /api/v1."""
        return self.request("POST", path, **kwargs)
