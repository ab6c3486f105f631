"""API tokens, for admins: create (with an optional lifetime), list (never the secret), revoke."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import PathId, SessionDep, require_scope
from backend.api.errors import ApiError, ErrorResponse
from backend.db.base import utcnow
from backend.db.models import ApiToken, Scope
from backend.schemas.tokens import TokenCreate, TokenCreated, TokenPublic, TokensPublic
from backend.security import create_token, list_tokens, parse_duration, revoke_token

router = APIRouter(prefix="/tokens", tags=["tokens"], dependencies=[Depends(require_scope(Scope.admin))],
                   responses={401: {"model": ErrorResponse}, 403: {"model": ErrorResponse}})


def token_public(row: ApiToken) -> TokenPublic:
    """The row as admins see it (operator by name)."""
    return TokenPublic(id=row.id, name=row.name, prefix=row.prefix, scope=row.scope,
                       operator=row.operator.name if row.operator else None, created_at=row.created_at,
                       last_used_at=row.last_used_at, expires_at=row.expires_at, revoked_at=row.revoked_at)


@router.post("", response_model=TokenCreated, status_code=201)
def create(body: TokenCreate, session: SessionDep) -> TokenCreated:
    """A new token; its secret is in this answer only."""
    expires_at = utcnow() + parse_duration(body.expires_in) if body.expires_in else None
    row, raw = create_token(session, scope=Scope(body.scope), name=body.name, operator=body.operator,
                            expires_at=expires_at)
    session.commit()
    return TokenCreated(**token_public(row).model_dump(), token=raw)


@router.get("", response_model=TokensPublic)
def list_all(session: SessionDep) -> TokensPublic:
    rows = [token_public(row) for row in list_tokens(session)]
    return TokensPublic(data=rows, count=len(rows))


@router.delete("/{token_id}", response_model=TokenPublic, responses={404: {"model": ErrorResponse}})
def revoke(token_id: PathId, session: SessionDep) -> TokenPublic:
    """Revoke a token: the API and the gateway refuse it from now on."""
    row = revoke_token(session, token_id=token_id)
    if row is None:
        raise ApiError(404, "not_found", "Token not found.")
    session.commit()
    return token_public(row)
