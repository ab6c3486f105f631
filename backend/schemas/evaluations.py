"""Evaluation results: the stable JSON CI reads, and the task x algorithm table."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel

from backend.schemas.common import ORMModel


class EvaluationPublic(ORMModel):
    """One evaluation over `n_episodes` seeded episodes (stable field names; CI depends on them)."""

    id: int
    run_id: int | None
    policy_id: int | None
    kind: str
    step: int
    n_episodes: int
    seed: int
    success_rate: float
    success_ci_low: float
    success_ci_high: float
    mean_reward: float
    std_reward: float
    collision_rate: float
    contact_rate: float
    converged: bool
    convergence_step: int | None
    convergence_wall_s: float | None
    created_at: datetime


class RunEvaluation(BaseModel):
    """`GET /runs/{id}/evaluation`: the run's latest final (else latest) evaluation, flattened for CI.

    `pc_success` and `avg_sum_reward` repeat `success_rate` (in percent) and `mean_reward` under
    LeRobot's `eval_info.json` names.
    """

    run_id: int
    run_status: str
    algorithm: str
    task: str
    seed: int
    evaluation_id: int
    kind: str
    step: int
    n: int
    success_rate: float
    success_ci: tuple[float, float]
    ci_method: str = "wilson-95"
    mean_reward: float
    std_reward: float
    collision_rate: float
    converged: bool
    time_to_convergence_steps: int | None
    time_to_convergence_s: float | None
    policy_id: int | None
    pc_success: float
    avg_sum_reward: float
    details: dict[str, Any]
    created_at: datetime


class EvaluationsPublic(BaseModel):
    """A page of evaluations."""

    data: list[EvaluationPublic]
    count: int


class SuccessCell(BaseModel):
    """Success of one algorithm on one task over its seeds (latest evaluation of each run)."""

    task: str
    algorithm: str
    runs: int
    mean: float
    std: float
    min: float
    max: float


class SuccessTable(BaseModel):
    """Task x algorithm success-rate table (the paper's Table IV), one cell per row."""

    data: list[SuccessCell]
    count: int
