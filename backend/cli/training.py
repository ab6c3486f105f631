"""Training commands: `dexlab train`, `dexlab eval run`, `dexlab eval check`."""

from __future__ import annotations

import json

import typer

eval_app = typer.Typer(help="Evaluate policies and check results (for CI).", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    """Add the training commands to `app`."""
    app.command("train")(train)
    app.add_typer(eval_app, name="eval")


def train(
    algo: str = typer.Option(..., "--algo", help="bc, sac, bc-sac, cl-sac, awac or ppo."),
    task: str = typer.Option(..., "--task", help="bottle, ball or drill."),
    dataset: str = typer.Option("", "--dataset", help="Demonstrations (needed by bc, bc-sac, cl-sac, awac)."),
    seed: int = typer.Option(42, "--seed"),
    preset: str = typer.Option("fast", "--preset", help="paper or fast."),
    budget_steps: int | None = typer.Option(None, "--budget-steps", help="Environment steps (bc: updates)."),
    overrides: str = typer.Option("{}", "--set", help='JSON object of config overrides, e.g. \'{"batch_size": 512}\'.'),
    detach: bool = typer.Option(False, "--detach", help="Return right after queueing."),
) -> None:
    """Queue a training run, show its progress, and print the run id alone on the last line."""
    from backend.cli.core import wait_for_run
    from backend.db.engine import check_database, get_engine, session_scope
    from backend.runs_service import JobSpecError, create_training_run
    from worker.jobs.dispatch import send_run

    try:
        extra = json.loads(overrides)
        if not isinstance(extra, dict):
            raise ValueError
    except ValueError:
        typer.secho("error: --set must be a JSON object", err=True, fg="red")
        raise typer.Exit(2) from None
    check_database(get_engine())
    try:
        with session_scope() as session:
            run = create_training_run(session, algorithm=algo, task=task, seed=seed, preset=preset,
                                      dataset=dataset or None, budget_steps=budget_steps, overrides=extra,
                                      created_by="cli")
    except JobSpecError as exc:
        typer.secho(f"error: {exc.field}: {exc}", err=True, fg="red")
        raise typer.Exit(2) from None
    send_run(run)
    typer.echo(f"queued run {run.id}: {algo} on {task}, seed {seed}, {run.total_steps:,} steps")
    status = "queued" if detach else wait_for_run(run.id)
    if status == "succeeded":
        _say_exported_policy(run.id)
    typer.echo(run.id)
    if status not in ("queued", "succeeded"):
        raise typer.Exit(1)


def _say_exported_policy(run_id: int) -> None:
    """Name the policy a finished run exported, with the command that evaluates it."""
    from sqlalchemy import select

    from backend.db.engine import get_sessionmaker
    from backend.db.models import Policy

    with get_sessionmaker()() as session:
        policy_id = session.scalar(select(Policy.id).where(Policy.run_id == run_id).order_by(Policy.id.desc()))
    if policy_id is not None:
        typer.echo(f"exported policy {policy_id}: dexlab eval run --policy {policy_id}")


@eval_app.command("run")
def eval_run(
    policy: int = typer.Option(..., "--policy", help="Policy id."),
    episodes: int = typer.Option(50, "--episodes", help="Seeded evaluation episodes."),
    seed: int = typer.Option(1000, "--seed"),
    detach: bool = typer.Option(False, "--detach"),
) -> None:
    """Queue a deterministic evaluation of a stored policy; prints the run id last."""
    from backend.cli.core import wait_for_run
    from backend.db.engine import check_database, get_engine, session_scope
    from backend.db.models import Policy
    from backend.runs_service import create_run
    from worker.jobs.dispatch import send_run

    check_database(get_engine())
    with session_scope() as session:
        row = session.get(Policy, policy)
        if row is None:
            typer.secho(f"error: no policy {policy}", err=True, fg="red")
            raise typer.Exit(2)
        run = create_run(session, kind="evaluate", algorithm=row.algorithm, task=row.task, seed=seed,
                         config={"policy_id": policy, "n_episodes": episodes, "steps": episodes},
                         name=f"eval-policy{policy}", created_by="cli")
    send_run(run)
    if not detach:
        wait_for_run(run.id)
    typer.echo(run.id)


@eval_app.command("check")
def eval_check(
    run: int = typer.Option(..., "--run", help="Run id."),
    min_success: float = typer.Option(0.9, "--min-success", help="Fail below this success rate."),
) -> None:
    """Fetch a run's evaluation over REST and exit 1 when its success rate is below the bar."""
    from backend.cli.client import ApiClient

    try:
        evaluation = ApiClient().get(f"/runs/{run}/evaluation")
    except RuntimeError as exc:
        typer.secho(f"error: {exc}", err=True, fg="red")
        raise typer.Exit(2) from None
    rate = float(evaluation["success_rate"])
    verdict = "PASS" if rate >= min_success else "FAIL"
    typer.echo(f"{verdict}: run {run} success {rate:.3f} (n={evaluation.get('n')}) vs bar {min_success:.3f}")
    if rate < min_success:
        raise typer.Exit(1)
