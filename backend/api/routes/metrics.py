"""Metric histories of a run: keys with summaries, downsampled series, raw CSV export."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query
from fastapi.responses import StreamingResponse

from backend.api.deps import MAX_INT, PageDep, PathId, SessionDep, require_scope
from backend.api.errors import ErrorResponse
from backend.api.routes.runs import get_run_or_404
from backend.db.models import Scope
from backend.schemas.metrics import MetricKeysPublic, MetricsPublic
from backend.services.metrics import iter_metrics_csv, metric_key_names, metric_keys, metric_series

router = APIRouter(prefix="/runs/{run_id}", tags=["metrics"], dependencies=[Depends(require_scope(Scope.read))],
                   responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})

MAX_KEYS = 50
KeysQuery = Annotated[list[str] | None, Query(max_length=MAX_KEYS,
                                              description="Metric keys (repeated or comma-separated).")]


def _split(keys: list[str] | None) -> list[str]:
    return list(dict.fromkeys(k for item in keys or [] for k in item.split(",") if k))[:MAX_KEYS]


@router.get("/metrics/keys", response_model=MetricKeysPublic)
def list_metric_keys(run_id: PathId, session: SessionDep, page: PageDep) -> MetricKeysPublic:
    """The run's metric keys with point count, step range, min, max and last value."""
    get_run_or_404(session, run_id)
    keys = metric_keys(session, run_id)
    return MetricKeysPublic(data=keys[page.offset:page.offset + page.limit], count=len(keys))


@router.get("/metrics", response_model=MetricsPublic)
def get_metrics(run_id: PathId, session: SessionDep, keys: KeysQuery = None,
                max_points: Annotated[int, Query(ge=2, le=20_000)] = 1000,
                step_min: Annotated[int | None, Query(ge=0, le=MAX_INT)] = None,
                step_max: Annotated[int | None, Query(ge=0, le=MAX_INT)] = None) -> MetricsPublic:
    """History of each key (all keys when none given), min/max-bucketed to at most `max_points`."""
    get_run_or_404(session, run_id)
    wanted = _split(keys) or metric_key_names(session, run_id)[:MAX_KEYS]
    data = [metric_series(session, run_id, key, max_points=max_points, step_min=step_min, step_max=step_max)
            for key in wanted]
    return MetricsPublic(run_id=run_id, data=data, count=len(data))


@router.get("/metrics.csv", response_class=StreamingResponse, responses={200: {"content": {"text/csv": {}}}})
def export_metrics_csv(run_id: PathId, session: SessionDep, keys: KeysQuery = None) -> StreamingResponse:
    """Every raw point of the given keys (all keys by default) as CSV: key,step,wall_time,value."""
    get_run_or_404(session, run_id)
    return StreamingResponse(iter_metrics_csv(session, run_id, _split(keys) or None), media_type="text/csv",
                             headers={"Content-Disposition": f'attachment; filename="run-{run_id}-metrics.csv"'})
