"""FastAPI dependencies: database session and token scopes."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Annotated

from fastapi import Depends, Path, Query, Request
from sqlalchemy.orm import Session

from backend.api.errors import ApiError
from backend.db.engine import get_sessionmaker
from backend.db.models import ApiToken, Scope
from backend.security import TokenRefused, check_token

_REFUSED = {"revoked": "Token revoked.", "expired": "Token expired."}


def get_db() -> Iterator[Session]:
    """One session per request, committed by the handler when it writes."""
    with get_sessionmaker()() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_db)]


def bearer_token(request: Request) -> str | None:
    """The token of `Authorization: Bearer ...` (or `?token=` for EventSource, which cannot set headers)."""
    header = request.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return request.query_params.get("token")


def require_scope(scope: Scope) -> Callable[..., ApiToken]:
    """Dependency that admits only tokens whose scope covers `scope` (401 without one, 403 too weak)."""

    def check(request: Request, session: SessionDep) -> ApiToken:
        raw = bearer_token(request)
        if not raw:
            raise ApiError(401, "unauthorized", "Missing bearer token (Authorization: Bearer <token>).")
        try:
            token = check_token(session, raw, Scope.read)
        except TokenRefused as refused:
            raise ApiError(401, "unauthorized", _REFUSED.get(refused.reason, "Invalid token.")) from None
        if not Scope(token.scope).allows(scope):
            raise ApiError(403, "forbidden", f"This action needs a token with scope '{scope.value}'.")
        session.commit()
        return token

    return check


ReadToken = Annotated[ApiToken, Depends(require_scope(Scope.read))]
WriteToken = Annotated[ApiToken, Depends(require_scope(Scope.write))]
AdminToken = Annotated[ApiToken, Depends(require_scope(Scope.admin))]


class Page:
    """`?limit=&offset=` of a list route."""

    def __init__(self, limit: Annotated[int, Query(ge=1, le=500)] = 50,
                 offset: Annotated[int, Query(ge=0, le=10_000_000)] = 0) -> None:
        self.limit, self.offset = limit, offset


PageDep = Annotated[Page, Depends()]

MAX_INT = 2**63 - 1
PathId = Annotated[int, Path(ge=1, le=MAX_INT)]
QueryId = Annotated[int | None, Query(ge=1, le=MAX_INT)]
