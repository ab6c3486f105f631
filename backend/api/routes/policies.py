"""Policies: list, detail, and download of weights + config as one zip."""

from __future__ import annotations

import io
import json
import zipfile
from typing import Annotated

from fastapi import APIRouter, Depends, Query
from fastapi.responses import Response
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.api.deps import PageDep, PathId, QueryId, SessionDep, require_scope
from backend.api.errors import ApiError, ErrorResponse
from backend.db.models import Policy, Scope
from backend.schemas.policies import PoliciesPublic, PolicyDetail, PolicyPublic
from backend.services.artifacts import WEIGHTS_NAME, read_weights

router = APIRouter(prefix="/policies", tags=["policies"], dependencies=[Depends(require_scope(Scope.read))],
                   responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})


def get_policy_or_404(session: Session, policy_id: int) -> Policy:
    """The policy, or a 404 in the error schema."""
    policy = session.get(Policy, policy_id)
    if policy is None:
        raise ApiError(404, "not_found", "Policy not found.")
    return policy


@router.get("", response_model=PoliciesPublic)
def list_policies(session: SessionDep, page: PageDep, run_id: QueryId = None,
                  task: Annotated[str | None, Query(max_length=32)] = None,
                  algorithm: Annotated[str | None, Query(max_length=32)] = None) -> PoliciesPublic:
    """Policies, newest first, filtered by run, task and algorithm."""
    query = select(Policy)
    if run_id is not None:
        query = query.where(Policy.run_id == run_id)
    if task:
        query = query.where(Policy.task == task)
    if algorithm:
        query = query.where(Policy.algorithm == algorithm)
    count = session.scalar(select(func.count()).select_from(query.subquery()))
    rows = session.scalars(query.order_by(Policy.id.desc()).limit(page.limit).offset(page.offset))
    return PoliciesPublic(data=[PolicyPublic.model_validate(p) for p in rows], count=count)


@router.get("/{policy_id}", response_model=PolicyDetail)
def get_policy(policy_id: PathId, session: SessionDep) -> PolicyDetail:
    """One policy with its config."""
    return PolicyDetail.model_validate(get_policy_or_404(session, policy_id))


@router.get("/{policy_id}/download", response_class=Response,
            responses={200: {"content": {"application/zip": {}}}})
def download_policy(policy_id: PathId, session: SessionDep) -> Response:
    """A zip of `policy.safetensors` and `config.json` (sha256 of the weights in the header)."""
    policy = get_policy_or_404(session, policy_id)
    try:
        weights = read_weights(policy)
    except OSError as exc:
        raise ApiError(404, "not_found", "Policy weights are missing from the artifact store.") from exc
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(WEIGHTS_NAME, weights)
        archive.writestr("config.json", json.dumps(policy.config, indent=2))
    return Response(buffer.getvalue(), media_type="application/zip",
                    headers={"Content-Disposition": f'attachment; filename="policy-{policy.id}.zip"',
                             "X-Weights-SHA256": policy.sha256})
