"""Core commands: config, db, token, worker, up, health, probe, cancel."""

from __future__ import annotations

import json
import time

import typer

db_app = typer.Typer(help="Database migrations.", no_args_is_help=True)
token_app = typer.Typer(help="API tokens.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    """Add the core commands to `app`."""
    app.command("config")(config)
    app.command("worker")(worker)
    app.command("up")(up)
    app.command("health")(health)
    app.command("probe")(probe)
    app.command("cancel")(cancel)
    app.add_typer(db_app, name="db")
    app.add_typer(token_app, name="token")


def config(as_json: bool = typer.Option(False, "--json", help="Print as JSON.")) -> None:
    """Print the effective settings (secrets masked)."""
    from backend.config import get_settings

    values = get_settings().masked()
    if as_json:
        typer.echo(json.dumps(values, indent=2))
        return
    width = max(len(k) for k in values)
    for key, value in values.items():
        typer.echo(f"DEXLAB_{key.upper():<{width}}  {value}")


@db_app.command("upgrade")
def db_upgrade(revision: str = typer.Argument("head")) -> None:
    """Apply migrations up to REVISION (default: head)."""
    from backend.db import migrate
    from backend.db.engine import check_database, get_engine

    check_database(get_engine(), schema=False)
    migrate.upgrade(revision)
    typer.echo(f"database at revision {migrate.current_revision()}")


@db_app.command("downgrade")
def db_downgrade(revision: str = typer.Argument(..., help="Target revision, or 'base'.")) -> None:
    """Revert migrations down to REVISION."""
    from backend.db import migrate
    from backend.db.engine import check_database, get_engine

    check_database(get_engine(), schema=False)
    migrate.downgrade(revision)
    typer.echo(f"database at revision {migrate.current_revision()}")


@db_app.command("current")
def db_current() -> None:
    """Print the database's migration revision."""
    from backend.db import migrate
    from backend.db.engine import check_database, get_engine

    check_database(get_engine(), schema=False)
    typer.echo(migrate.current_revision() or "none")


@token_app.command("create")
def token_create(
    scope: str = typer.Option("read", "--scope", help="read, write or admin."),
    name: str = typer.Option("", "--name", help="What the token is for."),
    operator: str = typer.Option("", "--operator", help="Operator the token belongs to."),
    expires_in: str = typer.Option("", "--expires-in", help="Lifetime like 30d, 12h, 15m or 90s (default: none)."),
) -> None:
    """Create a token; the token itself is printed alone on the last line (shown once)."""
    from backend.db.base import utcnow
    from backend.db.engine import check_database, get_engine, session_scope
    from backend.db.models import Scope
    from backend.security import create_token, parse_duration

    try:
        chosen = Scope(scope)
    except ValueError:
        typer.secho(f"error: unknown scope {scope!r}; choose one of read, write, admin", err=True, fg="red")
        raise typer.Exit(2) from None
    try:
        expires_at = utcnow() + parse_duration(expires_in) if expires_in else None
    except ValueError as exc:
        typer.secho(f"error: --expires-in: {exc}", err=True, fg="red")
        raise typer.Exit(2) from None
    check_database(get_engine())
    with session_scope() as session:
        row, raw = create_token(session, scope=chosen, name=name, operator=operator or None, expires_at=expires_at)
        until = f", expires {expires_at.isoformat(timespec='seconds')}" if expires_at else ""
        typer.echo(f"created {chosen.value} token {row.prefix}... (id {row.id}{until}); "
                   "store it now, it is not shown again:")
    typer.echo(raw)


@token_app.command("list")
def token_list(as_json: bool = typer.Option(False, "--json", help="Print as JSON.")) -> None:
    """List tokens (id, scope, name, created, expires, revoked); never the secret."""
    from datetime import datetime

    from backend.db.engine import check_database, get_engine, session_scope
    from backend.security import list_tokens

    def when(value: datetime | None) -> str:
        return value.isoformat(timespec="seconds") if value else "-"

    check_database(get_engine())
    with session_scope() as session:
        rows = [{"id": r.id, "prefix": r.prefix, "scope": r.scope, "name": r.name,
                 "operator": r.operator.name if r.operator else None, "created": when(r.created_at),
                 "expires": when(r.expires_at), "revoked": when(r.revoked_at)} for r in list_tokens(session)]
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    typer.echo(f"{'id':>5}  {'prefix':<12} {'scope':<6} {'created':<25} {'expires':<25} {'revoked':<25} name")
    for r in rows:
        typer.echo(f"{r['id']:>5}  {r['prefix']:<12} {r['scope']:<6} {r['created']:<25} {r['expires']:<25} "
                   f"{r['revoked']:<25} {r['name']}")


@token_app.command("revoke")
def token_revoke(token_id: int = typer.Argument(..., help="Token id (see `dexlab token list`).")) -> None:
    """Revoke a token: the API and the gateway refuse it from now on."""
    from backend.db.engine import check_database, get_engine, session_scope
    from backend.security import revoke_token

    check_database(get_engine())
    with session_scope() as session:
        row = revoke_token(session, token_id=token_id)
        if row is None:
            typer.secho(f"error: no token {token_id}", err=True, fg="red")
            raise typer.Exit(1)
        typer.echo(f"token {row.prefix}... (id {row.id}) revoked at {row.revoked_at.isoformat(timespec='seconds')}")


def worker(
    queues: str = typer.Option("train,eval,default", "--queues", "-Q", help="Queues to consume."),
    concurrency: int = typer.Option(0, "--concurrency", "-c", help="Parallel tasks (default from settings)."),
    name: str = typer.Option("", "--name", "-n", help="Worker name (default worker-<pid>@<host>)."),
    loglevel: str = typer.Option("INFO", "--loglevel"),
    quiet: bool = typer.Option(False, "--quiet", help="No Celery banner, no superuser warning (`dexlab up`)."),
) -> None:
    """Run a Celery worker process that executes training and evaluation jobs."""
    import os
    import sys
    import warnings

    from backend.config import get_settings
    from backend.db.engine import check_database, get_engine
    from worker.preflight import check_broker, declare_queues

    settings = get_settings()
    check_database(get_engine())
    check_broker(settings.broker_url)
    declare_queues(settings.broker_url, [q for q in queues.split(",") if q])
    from worker.celery_app import app as celery_app

    node = name or f"worker-{os.getpid()}@%h"
    # training is CPU-bound for minutes; a realtime teleop loop on the same host must not wait behind it
    os.nice(settings.worker_nice)
    if quiet:  # JSON-only content, so running as root (a container) is safe: Celery's warning is noise here
        from celery.exceptions import SecurityWarning

        warnings.filterwarnings("ignore", message="You're running the worker with superuser privileges",
                                category=SecurityWarning)
        # Celery writes its banner and "Warm shutdown" to the original stdout; its log lines and ours go to stderr
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
        sys.stdout = sys.stderr
    celery_app.worker_main([*(["--quiet"] if quiet else []), "worker", "-Q", queues, "--pool", "threads", "-c",
                            str(concurrency or settings.worker_concurrency), "-n", node,
                            "--loglevel", loglevel, "--without-gossip", "--without-mingle"])


def up(
    no_worker: bool = typer.Option(False, "--no-worker", help="Do not start a worker."),
    task: str = typer.Option("bottle", "--robot-task", help="Task of the simulated robot endpoint."),
) -> None:
    """Migrate, then run API, gateway, worker and simulated robot until Ctrl-C."""
    from backend.supervisor import run_system

    raise typer.Exit(run_system(start_worker=not no_worker, robot_task=task))


def health() -> None:
    """Ask the running API for its health and print it."""
    from backend.cli.client import ApiClient

    typer.echo(json.dumps(ApiClient().get("/health"), indent=2))


def probe(
    steps: int = typer.Option(10, help="Steps of the probe job."),
    step_seconds: float = typer.Option(0.1, help="Seconds per step."),
    detach: bool = typer.Option(False, "--detach", help="Return right after queueing."),
) -> None:
    """Queue a probe job (no training) to check queue, worker, progress and heartbeats end to end."""
    from backend.db.engine import check_database, get_engine, session_scope
    from backend.runs_service import create_run
    from worker.jobs.dispatch import send_run

    check_database(get_engine())
    with session_scope() as session:
        run = create_run(session, kind="probe", algorithm="probe", task="none",
                         config={"steps": steps, "step_seconds": step_seconds}, created_by="cli")
    send_run(run)
    if not detach:
        wait_for_run(run.id)
    typer.echo(run.id)


def cancel(run_id: int = typer.Argument(..., help="Run id.")) -> None:
    """Cancel a queued or running run (a running one stops within seconds)."""
    from backend.db.engine import session_scope
    from worker.jobs.runs import request_cancel

    with session_scope() as session:
        run = request_cancel(session, run_id)
        if run is None:
            typer.secho(f"error: no run {run_id}", err=True, fg="red")
            raise typer.Exit(1)
        typer.echo(f"run {run_id}: {run.status}{' (stopping)' if run.status == 'running' else ''}")


def wait_for_run(run_id: int, poll: float = 0.5) -> str:
    """Show a progress bar until the run finishes; returns its final status."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from backend.db.engine import get_sessionmaker
    from backend.db.models import Run, RunStatus

    with Progress(TextColumn("run {task.fields[run]}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TextColumn("{task.fields[status]} {task.fields[msg]}"), TimeElapsedColumn(),
                  transient=False) as bar:
        handle = bar.add_task("run", total=1.0, run=run_id, status="queued", msg="")
        while True:
            with get_sessionmaker()() as session:
                run = session.get(Run, run_id)
                status, progress, msg, error = run.status, run.progress, run.progress_message, run.error
            bar.update(handle, completed=progress, status=status, msg=msg[:60])
            if RunStatus(status).finished:
                break
            time.sleep(poll)
    if status != RunStatus.succeeded.value:
        typer.secho(f"run {run_id} {status}" + (f": {error.splitlines()[0]}" if error else ""), err=True, fg="red")
    return status
