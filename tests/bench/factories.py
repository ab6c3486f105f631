"""Tiny synthetic result summaries for the bench tests."""

from __future__ import annotations

from typing import Any

from backend.runs_service import build_train_config
from worker.bench.plan import ReproduceOptions, dataset_name
from worker.bench.results import (
    CodeVersion,
    Convergence,
    Curve,
    EvalPoint,
    FinalEvaluation,
    Machine,
    RunSummary,
    task_revision,
)


def make_summary(algorithm: str = "cl-sac", seed: int = 42, success: float = 0.9, *, task: str = "bottle",
                 n_demos: int | None = 15, role: str = "comparison", variant: str | None = None,
                 variant_overrides: dict[str, Any] | None = None, curve: tuple[float, ...] = (0.5, 0.7, 0.9),
                 converged: bool = False, episodes: int = 50, budget: int = 300) -> RunSummary:
    """A plausible finished run: `success` of `episodes` final episodes, one eval per 100 steps."""
    overrides = {**(variant_overrides or {}), **({"max_demos": n_demos} if n_demos else {})}
    config = build_train_config(algorithm=algorithm, task=task, budget_steps=budget, overrides=overrides)
    successes = round(success * episodes)
    points = [EvalPoint(step=100 * (i + 1), wall_s=10.0 * (i + 1), success_rate=s, mean_reward=1000 * s)
              for i, s in enumerate(curve)]
    return RunSummary(
        task=task, task_revision=task_revision(task), algorithm=algorithm, variant=variant,
        variant_overrides=variant_overrides or {}, seed=seed,
        n_demos=n_demos, role=role, preset="fast", budget_steps=budget, config=config, final_episodes=episodes,  # type: ignore[arg-type]
        final=FinalEvaluation(n_episodes=episodes, successes=successes, success_rate=successes / episodes,
                              success_ci_low=0.0, success_ci_high=1.0, mean_reward=1000 * success, std_reward=5.0,
                              collision_rate=0.1, contact_rate=0.5, mean_length=60.0, seed=seed + 1_000_000),
        best=max(points, key=lambda p: p.success_rate, default=None), evaluations=points,
        convergence=Convergence(converged=converged, step=200 if converged else None,
                                wall_s=120.0 if converged else None, evaluations=2 if converged else None,
                                theta=0.8, window=3),
        metrics={"diag/demo_mse": Curve(step=[100, 200], value=[0.01, 0.02])}, wall_s=300.0, eval_wall_s=20.0,
        dataset=dataset_name(ReproduceOptions(), task) if n_demos else None,
        code=CodeVersion(commit="0123456789abcdef", dirty=False),
        machine=Machine(host="test", worker="bench-0@test", processor="cpu", cores=2, platform="linux"),
        run_id=seed, eval_run_id=seed + 1, finished_at="2026-12-18T00:00:00Z", command="dexlab bench reproduce")
