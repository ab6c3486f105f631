"""Episodes: list with filters, detail, per-step arrays, and labelling (discard is a label)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.api.deps import PageDep, PathId, QueryId, SessionDep, require_scope
from backend.api.errors import ApiError, ErrorResponse
from backend.db.models import Episode as EpisodeRow
from backend.db.models import EpisodeArray, EpisodeLabel, EpisodeStatus, Scope
from backend.schemas.episodes import (
    EpisodeDetail,
    EpisodePublic,
    EpisodesPublic,
    EpisodeSteps,
    EpisodeUpdate,
    StepArray,
)
from backend.store.episodes import load_episode_arrays

router = APIRouter(prefix="/episodes", tags=["episodes"],
                   responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})
read = [Depends(require_scope(Scope.read))]


def _get(session: Session, episode_id: int) -> EpisodeRow:
    episode = session.get(EpisodeRow, episode_id)
    if episode is None:
        raise ApiError(404, "not_found", "Episode not found.")
    return episode


@router.get("", response_model=EpisodesPublic, dependencies=read)
def list_episodes(session: SessionDep, page: PageDep, dataset_id: QueryId = None,
                  task: Annotated[str | None, Query(max_length=32)] = None,
                  label: EpisodeLabel | None = None, status: EpisodeStatus | None = None) -> EpisodesPublic:
    """Episodes, newest first, filtered by dataset, task, label and status."""
    query = select(EpisodeRow)
    if dataset_id is not None:
        query = query.where(EpisodeRow.dataset_id == dataset_id)
    if task:
        query = query.where(EpisodeRow.task == task)
    if label is not None:
        query = query.where(EpisodeRow.label == label.value)
    if status is not None:
        query = query.where(EpisodeRow.status == status.value)
    count = session.scalar(select(func.count()).select_from(query.subquery()))
    rows = session.scalars(query.order_by(EpisodeRow.id.desc()).limit(page.limit).offset(page.offset))
    return EpisodesPublic(data=[EpisodePublic.model_validate(e) for e in rows], count=count)


@router.get("/{episode_id}", response_model=EpisodeDetail, dependencies=read)
def get_episode(episode_id: PathId, session: SessionDep) -> EpisodeDetail:
    """Episode metadata and the names of its arrays."""
    episode = _get(session, episode_id)
    names = session.scalars(select(EpisodeArray.name).where(EpisodeArray.episode_id == episode_id)
                            .order_by(EpisodeArray.name))
    return EpisodeDetail(**EpisodePublic.model_validate(episode).model_dump(), meta=episode.meta or {},
                         array_names=list(names))


@router.get("/{episode_id}/steps", response_model=EpisodeSteps, dependencies=read)
def get_episode_steps(episode_id: PathId, session: SessionDep,
                      names: Annotated[list[str] | None, Query(max_length=64)] = None,
                      start: Annotated[int, Query(ge=0)] = 0,
                      stop: Annotated[int | None, Query(ge=0)] = None) -> EpisodeSteps:
    """Per-step arrays over [start, stop): all step arrays by default (raw `hand.*` frames on request)."""
    episode = _get(session, episode_id)
    wanted = [n for item in names or [] for n in item.split(",") if n] or None
    arrays = load_episode_arrays(session, [episode_id], wanted)[episode_id]
    if wanted is None:
        arrays = {k: v for k, v in arrays.items() if not k.startswith("hand.")}
    missing = sorted(set(wanted or []) - set(arrays))
    if missing:
        raise ApiError(404, "not_found", f"Episode has no array {missing[0]!r}.")
    end = episode.num_steps if stop is None else min(stop, episode.num_steps)
    end = max(end, start)
    out = {}
    for name, array in sorted(arrays.items()):
        part = array if name.startswith("hand.") else array[start:end]
        out[name] = StepArray(dtype=str(part.dtype), shape=list(part.shape), data=part.tolist())
    return EpisodeSteps(episode_id=episode_id, num_steps=episode.num_steps, start=start, stop=end, arrays=out)


@router.patch("/{episode_id}", response_model=EpisodePublic, dependencies=[Depends(require_scope(Scope.write))])
def update_episode(episode_id: PathId, body: EpisodeUpdate, session: SessionDep) -> EpisodePublic:
    """Label an episode (success, failure, unlabelled, discard) or edit its notes."""
    episode = _get(session, episode_id)
    if body.label is not None:
        episode.label = body.label.value
    if body.notes is not None:
        episode.notes = body.notes
    session.commit()
    return EpisodePublic.model_validate(episode)
