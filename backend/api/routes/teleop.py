"""`POST /api/v1/teleop/links`: a short-lived write token in a /teleop link (and its QR code) for a headset."""

from __future__ import annotations

import io
from datetime import timedelta

import segno
from fastapi import APIRouter

from backend.api.deps import SessionDep, WriteToken
from backend.api.errors import ErrorResponse
from backend.db.base import utcnow
from backend.db.models import Scope
from backend.schemas.teleop import TeleopLinkCreate, TeleopLinkPublic
from backend.security import create_token

router = APIRouter(prefix="/teleop", tags=["teleop"], responses={403: {"model": ErrorResponse}})


@router.post("/links", response_model=TeleopLinkPublic, status_code=201)
def create_link(body: TeleopLinkCreate, session: SessionDep, token: WriteToken) -> TeleopLinkPublic:
    """A write token valid for `ttl_minutes`, for the caller's operator, inside a link to the teleop page."""
    expires_at = utcnow() + timedelta(minutes=body.ttl_minutes)
    _, raw = create_token(session, scope=Scope.write, name="teleop link",
                          operator=token.operator.name if token.operator else None, expires_at=expires_at)
    session.commit()
    url = f"{body.base_url.rstrip('/')}/teleop#token={raw}"
    svg = io.BytesIO()
    segno.make(url, error="m").save(svg, kind="svg", scale=4, border=2, xmldecl=False)
    return TeleopLinkPublic(token=raw, expires_at=expires_at, url=url, qr_svg=svg.getvalue().decode())
