"""Runs: create from a validated job spec, list (filter, sort, page), detail, cancel, retry, live stream."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query
from fastapi.responses import StreamingResponse
from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from backend.api.deps import PageDep, PathId, QueryId, SessionDep, WriteToken, require_scope
from backend.api.errors import ApiError, ErrorField, ErrorResponse
from backend.db.engine import get_sessionmaker
from backend.db.models import Dataset, Evaluation, Metric, Run, RunStatus, Scope
from backend.runs_service import JobSpecError, apply_budget, create_run
from backend.schemas.runs import RunCreate, RunDetail, RunPublic, RunSort, RunsPublic

router = APIRouter(prefix="/runs", tags=["runs"],
                   responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})
read = [Depends(require_scope(Scope.read))]
write = [Depends(require_scope(Scope.write))]

PROBE_OVERRIDES = {"step_seconds"}
STREAM_SECONDS = 600.0


def best_success_column() -> Any:
    """Correlated subquery: the run's best evaluated success rate."""
    return (select(func.max(Evaluation.success_rate)).where(Evaluation.run_id == Run.id)
            .correlate(Run).scalar_subquery().label("best_success"))


def get_run_or_404(session: Session, run_id: int) -> Run:
    """The run, or a 404 in the error schema."""
    run = session.get(Run, run_id)
    if run is None:
        raise ApiError(404, "not_found", "Run not found.")
    return run


def _detail(session: Session, run: Run) -> RunDetail:
    best = session.scalar(select(func.max(Evaluation.success_rate)).where(Evaluation.run_id == run.id))
    return RunDetail.model_validate(run).model_copy(update={"best_success": best})


def _invalid(loc: str, message: str) -> ApiError:
    return ApiError(422, "invalid_input", message, [ErrorField(loc=["body", loc], message=message)])


def resolve_spec(session: Session, spec: RunCreate) -> tuple[dict[str, Any], int | None]:
    """The run's config and dataset id; raises a 422 ApiError naming the offending field."""
    dataset_id = None
    if spec.dataset:
        dataset_id = session.scalar(select(Dataset.id).where(Dataset.name == spec.dataset))
        if dataset_id is None:
            raise _invalid("dataset", f"Unknown dataset {spec.dataset!r}.")
    if spec.kind == "probe":
        unknown = sorted(set(spec.overrides) - PROBE_OVERRIDES)
        if unknown:
            raise _invalid("overrides", f"Unknown probe field(s) {', '.join(unknown)}. Valid fields: step_seconds")
        step_seconds = spec.overrides.get("step_seconds", 0.2)
        if isinstance(step_seconds, bool) or not isinstance(step_seconds, int | float) \
                or not 0 <= step_seconds <= 10:
            raise _invalid("overrides", "step_seconds must be a number between 0 and 10.")
        return {"steps": spec.budget_steps or 20, "step_seconds": float(step_seconds)}, dataset_id
    try:
        from worker.learn.config import resolve_config
    except ImportError:
        return {**spec.overrides, "algorithm": spec.algorithm, "preset": spec.preset}, dataset_id
    overrides = dict(spec.overrides)
    if spec.budget_steps is not None:
        try:
            apply_budget(spec.algorithm, spec.budget_steps, overrides)
        except JobSpecError as exc:
            raise _invalid(exc.field, str(exc)) from exc
    try:
        return resolve_config(spec.algorithm, spec.preset, overrides), dataset_id
    except ValueError as exc:
        message = str(exc)
        loc = ("algorithm" if message.startswith("Unknown algorithm")
               else "preset" if message.startswith("Unknown preset") else "overrides")
        raise _invalid(loc, message) from exc


def _enqueue(runs: list[Run]) -> None:
    from worker.jobs.dispatch import send_run

    try:
        for run in runs:
            send_run(run)
    except Exception as exc:  # noqa: BLE001 - broker errors of any kind become one 503
        raise ApiError(503, "broker_unavailable",
                       "Run saved but the queue is unreachable; it starts when a worker recovers it.") from exc


@router.post("", response_model=RunsPublic, status_code=201, dependencies=write)
def create_runs(spec: RunCreate, session: SessionDep, token: WriteToken) -> RunsPublic:
    """Validate the job spec, then queue one run per seed."""
    config, dataset_id = resolve_spec(session, spec)
    created_by = token.operator.name if token.operator else token.name
    runs = []
    for seed in spec.seed_list():
        name = f"{spec.name}-s{seed}" if spec.name and len(spec.seed_list()) > 1 else spec.name
        runs.append(create_run(session, kind=spec.kind, algorithm=spec.algorithm, task=spec.task, config=config,
                               seed=seed, preset=spec.preset, dataset_id=dataset_id, name=name,
                               created_by=created_by))
    _enqueue(runs)
    return RunsPublic(data=[RunPublic.model_validate(r) for r in runs], count=len(runs))


def _filtered(query: Select, status: list[RunStatus] | None, algorithm: str | None, task: str | None,
              kind: str | None, dataset_id: int | None, q: str | None) -> Select:
    if status:
        query = query.where(Run.status.in_([s.value for s in status]))
    if algorithm:
        query = query.where(Run.algorithm.in_(algorithm.split(",")))
    if task:
        query = query.where(Run.task.in_(task.split(",")))
    if kind:
        query = query.where(Run.kind == kind)
    if dataset_id is not None:
        query = query.where(Run.dataset_id == dataset_id)
    if q:
        query = query.where(Run.name.contains(q, autoescape=True))
    return query


@router.get("", response_model=RunsPublic, dependencies=read)
def list_runs(session: SessionDep, page: PageDep,
              status: Annotated[list[RunStatus] | None, Query()] = None,
              algorithm: Annotated[str | None, Query(max_length=200)] = None,
              task: Annotated[str | None, Query(max_length=100)] = None,
              kind: Annotated[str | None, Query(max_length=16)] = None,
              dataset_id: QueryId = None,
              q: Annotated[str | None, Query(max_length=100, description="Name contains.")] = None,
              sort: RunSort = "-id") -> RunsPublic:
    """Runs filtered by status, algorithm(s), task(s), kind, dataset and name; sorted; paged."""
    best = best_success_column()
    query = _filtered(select(Run, best), status, algorithm, task, kind, dataset_id, q)
    count = session.scalar(_filtered(select(func.count()).select_from(Run), status, algorithm, task, kind,
                                     dataset_id, q))
    column = best if sort.lstrip("-") == "best_success" else getattr(Run, sort.lstrip("-"))
    order = column.desc() if sort.startswith("-") else column.asc()
    rows = session.execute(query.order_by(order.nulls_last(), Run.id.desc()).limit(page.limit).offset(page.offset))
    data = [RunPublic.model_validate(run).model_copy(update={"best_success": b}) for run, b in rows]
    return RunsPublic(data=data, count=count)


@router.get("/{run_id}", response_model=RunDetail, dependencies=read)
def get_run(run_id: PathId, session: SessionDep) -> RunDetail:
    """One run with its resolved config."""
    return _detail(session, get_run_or_404(session, run_id))


@router.post("/{run_id}/cancel", response_model=RunDetail, dependencies=write)
def cancel_run(run_id: PathId, session: SessionDep) -> RunDetail:
    """Cancel: a queued run at once, a running one within a heartbeat; a finished run is left as is."""
    from worker.jobs.runs import request_cancel

    run = request_cancel(session, run_id)
    if run is None:
        raise ApiError(404, "not_found", "Run not found.")
    return _detail(session, run)


@router.post("/{run_id}/retry", response_model=RunDetail, status_code=201, dependencies=write,
             responses={409: {"model": ErrorResponse}})
def retry_run(run_id: PathId, session: SessionDep, token: WriteToken) -> RunDetail:
    """Queue a new run with the same spec as a failed or cancelled one."""
    old = get_run_or_404(session, run_id)
    if old.status not in (RunStatus.failed.value, RunStatus.cancelled.value):
        raise ApiError(409, "conflict", "Only failed or cancelled runs can be retried.")
    run = create_run(session, kind=old.kind, algorithm=old.algorithm, task=old.task, config=dict(old.config),
                     seed=old.seed, preset=old.preset, dataset_id=old.dataset_id, name=f"{old.name}-retry",
                     created_by=token.operator.name if token.operator else token.name)
    _enqueue([run])
    return _detail(session, run)


def _snapshot(session: Session, run_id: int) -> dict[str, Any] | None:
    run = session.get(Run, run_id)
    if run is None:
        return None
    session.refresh(run)
    points, last_step = session.execute(select(func.count(), func.max(Metric.step))
                                        .where(Metric.run_id == run_id)).one()
    return {"id": run.id, "status": run.status, "progress": run.progress, "progress_message": run.progress_message,
            "current_step": run.current_step, "total_steps": run.total_steps, "points": points,
            "last_step": last_step, "error": run.error}


def _events(run_id: PathId, interval: float) -> Iterator[str]:
    deadline = time.monotonic() + STREAM_SECONDS
    last: dict[str, Any] | None = None
    with get_sessionmaker()() as session:
        while time.monotonic() < deadline:
            snap = _snapshot(session, run_id)
            session.rollback()
            if snap is None:
                return
            if snap != last:
                yield f"event: run\ndata: {json.dumps(snap)}\n\n"
                last = snap
            else:
                yield ": keep-alive\n\n"
            if RunStatus(snap["status"]).finished:
                yield "event: end\ndata: {}\n\n"
                return
            time.sleep(interval)


@router.get("/{run_id}/stream", dependencies=read, response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}})
def stream_run(run_id: PathId, session: SessionDep,
               interval: Annotated[float, Query(ge=0.2, le=10)] = 1.0) -> StreamingResponse:
    """Server-sent events: `run` (status, progress, metric point count) whenever it changes, `end` when
    the run finishes. Pass the token as `?token=` from EventSource."""
    get_run_or_404(session, run_id)
    return StreamingResponse(_events(run_id, interval), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
