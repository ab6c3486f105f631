"""Datasets: list, detail (episode counts by label) and export as LeRobot v3 or robomimic HDF5."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query
from fastapi.responses import FileResponse
from sqlalchemy import func, select
from sqlalchemy.orm import Session
from starlette.background import BackgroundTask

from backend.api.deps import PageDep, PathId, SessionDep, require_scope
from backend.api.errors import ApiError, ErrorResponse
from backend.db.models import Dataset, Episode, Scope
from backend.schemas.datasets import DatasetPublic, DatasetsPublic

router = APIRouter(prefix="/datasets", tags=["datasets"], dependencies=[Depends(require_scope(Scope.read))],
                   responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})


def _public(session: Session, dataset: Dataset) -> DatasetPublic:
    rows = session.execute(select(Episode.label, func.count(), func.coalesce(func.sum(Episode.num_steps), 0))
                           .where(Episode.dataset_id == dataset.id).group_by(Episode.label)).all()
    labels = {label: count for label, count, _ in rows}
    return DatasetPublic(id=dataset.id, name=dataset.name, task=dataset.task, description=dataset.description,
                         created_at=dataset.created_at, episodes=sum(labels.values()),
                         steps=int(sum(steps for _, _, steps in rows)), labels=labels)


def get_dataset_or_404(session: Session, dataset_id: int) -> Dataset:
    """The dataset, or a 404 in the error schema."""
    dataset = session.get(Dataset, dataset_id)
    if dataset is None:
        raise ApiError(404, "not_found", "Dataset not found.")
    return dataset


@router.get("", response_model=DatasetsPublic)
def list_datasets(session: SessionDep, page: PageDep,
                  task: Annotated[str | None, Query(max_length=32)] = None) -> DatasetsPublic:
    """Datasets, newest first, optionally of one task."""
    query = select(Dataset)
    if task:
        query = query.where(Dataset.task == task)
    count = session.scalar(select(func.count()).select_from(query.subquery()))
    rows = session.scalars(query.order_by(Dataset.id.desc()).limit(page.limit).offset(page.offset))
    return DatasetsPublic(data=[_public(session, d) for d in rows], count=count)


@router.get("/{dataset_id}", response_model=DatasetPublic)
def get_dataset(dataset_id: PathId, session: SessionDep) -> DatasetPublic:
    """One dataset with its episode counts."""
    return _public(session, get_dataset_or_404(session, dataset_id))


@router.get("/{dataset_id}/export", response_class=FileResponse,
            responses={200: {"content": {"application/zip": {}, "application/x-hdf5": {}}},
                       409: {"model": ErrorResponse}})
def export_dataset(dataset_id: PathId, session: SessionDep,
                   format: Annotated[Literal["lerobot", "robomimic"], Query()] = "lerobot") -> FileResponse:
    """Download the dataset as a LeRobot v3 folder (zip) or one robomimic HDF5 file."""
    dataset = get_dataset_or_404(session, dataset_id)
    from backend.exports import export_lerobot, export_robomimic

    tmp = Path(tempfile.mkdtemp(prefix="dexlab-export-"))
    cleanup = BackgroundTask(shutil.rmtree, tmp, ignore_errors=True)
    try:
        if format == "robomimic":
            out = tmp / f"{dataset.name}.hdf5"
            export_robomimic(session, dataset.name, out)
            return FileResponse(out, media_type="application/x-hdf5", filename=out.name, background=cleanup)
        export_lerobot(session, dataset.name, tmp / dataset.name)
        archive = shutil.make_archive(str(tmp / f"{dataset.name}-lerobot"), "zip", tmp, dataset.name)
        return FileResponse(archive, media_type="application/zip", filename=Path(archive).name,
                            background=cleanup)
    except (LookupError, ValueError) as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ApiError(409, "export_failed", f"Export failed: {exc}") from exc
