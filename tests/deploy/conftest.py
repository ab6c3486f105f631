"""The deployment tests use the API tests' fixtures (client, auth)."""

from tests.api.conftest import auth, client  # noqa: F401
