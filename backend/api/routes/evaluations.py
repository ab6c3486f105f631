"""Evaluations: the stable JSON CI reads per run, every evaluation of a run, the task x algorithm table."""

from __future__ import annotations

from statistics import mean, pstdev

from fastapi import APIRouter, Depends
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.api.deps import PageDep, PathId, SessionDep, require_scope
from backend.api.errors import ApiError, ErrorResponse
from backend.api.routes.runs import get_run_or_404
from backend.db.models import Evaluation, Run, Scope
from backend.schemas.evaluations import (
    EvaluationPublic,
    EvaluationsPublic,
    RunEvaluation,
    SuccessCell,
    SuccessTable,
)

router = APIRouter(tags=["evaluations"], dependencies=[Depends(require_scope(Scope.read))],
                   responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})


def _latest(session: Session, run_id: int) -> Evaluation | None:
    """The newest `final` evaluation of a run, else its newest evaluation of any kind."""
    base = select(Evaluation).where(Evaluation.run_id == run_id)
    return (session.scalar(base.where(Evaluation.kind == "final").order_by(Evaluation.id.desc()).limit(1))
            or session.scalar(base.order_by(Evaluation.id.desc()).limit(1)))


@router.get("/runs/{run_id}/evaluation", response_model=RunEvaluation)
def get_run_evaluation(run_id: PathId, session: SessionDep) -> RunEvaluation:
    """Success rate with its Wilson interval, n, mean reward, time to convergence and policy id."""
    run = get_run_or_404(session, run_id)
    ev = _latest(session, run_id)
    if ev is None:
        raise ApiError(404, "not_found", "Run has no evaluation yet.")
    return RunEvaluation(
        run_id=run.id, run_status=run.status, algorithm=run.algorithm, task=run.task, seed=run.seed,
        evaluation_id=ev.id, kind=ev.kind, step=ev.step, n=ev.n_episodes, success_rate=ev.success_rate,
        success_ci=(ev.success_ci_low, ev.success_ci_high), mean_reward=ev.mean_reward, std_reward=ev.std_reward,
        collision_rate=ev.collision_rate, converged=ev.converged, time_to_convergence_steps=ev.convergence_step,
        time_to_convergence_s=ev.convergence_wall_s, policy_id=ev.policy_id, pc_success=100.0 * ev.success_rate,
        avg_sum_reward=ev.mean_reward, details=ev.details or {}, created_at=ev.created_at)


@router.get("/runs/{run_id}/evaluations", response_model=EvaluationsPublic)
def list_run_evaluations(run_id: PathId, session: SessionDep, page: PageDep) -> EvaluationsPublic:
    """Every evaluation of a run (periodic and final), in step order."""
    get_run_or_404(session, run_id)
    rows = list(session.scalars(select(Evaluation).where(Evaluation.run_id == run_id)
                                .order_by(Evaluation.step, Evaluation.id)))
    data = [EvaluationPublic.model_validate(e) for e in rows[page.offset:page.offset + page.limit]]
    return EvaluationsPublic(data=data, count=len(rows))


@router.get("/evaluations/table", response_model=SuccessTable)
def success_table(session: SessionDep, page: PageDep, kind: str = "train") -> SuccessTable:
    """Task x algorithm success rates: mean, std, min, max over runs (latest final evaluation of each)."""
    cells: dict[tuple[str, str], list[float]] = {}
    runs = session.execute(select(Run.id, Run.task, Run.algorithm).where(Run.kind == kind)).all()
    for run_id, task, algorithm in runs:
        ev = _latest(session, run_id)
        if ev is not None:
            cells.setdefault((task, algorithm), []).append(ev.success_rate)
    data = [SuccessCell(task=t, algorithm=a, runs=len(v), mean=mean(v), std=pstdev(v), min=min(v), max=max(v))
            for (t, a), v in sorted(cells.items())]
    return SuccessTable(data=data[page.offset:page.offset + page.limit], count=len(data))
