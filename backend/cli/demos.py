"""`dexlab demos expert`: fill a dataset with scripted-expert episodes (no headset needed)."""

from __future__ import annotations

import typer

demos_app = typer.Typer(help="Demonstration datasets without a headset.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    """Add the demos commands to `app`."""
    app.add_typer(demos_app, name="demos")


@demos_app.command("expert")
def expert(
    task: str = typer.Option(..., "--task", help="bottle, ball or drill."),
    dataset: str = typer.Option(..., "--dataset", help="Dataset to add the episodes to (created if new)."),
    episodes: int = typer.Option(15, "--episodes", min=1),
    seed: int = typer.Option(0, "--seed", help="Seed of the first episode; the next ones count up."),
) -> None:
    """Record scripted-expert episodes, labelled success/failure by their simulated outcome."""
    from rich.progress import Progress

    from backend.db.engine import check_database, get_engine
    from backend.runs_service import TASKS
    from worker.jobs.expert_dataset import record_expert_dataset

    if task not in TASKS:
        typer.secho(f"error: unknown task {task!r}; choose one of {', '.join(TASKS)}", err=True, fg="red")
        raise typer.Exit(2)
    check_database(get_engine())
    with Progress() as bar:
        handle = bar.add_task(f"{task} expert", total=episodes)
        successes = record_expert_dataset(task, dataset, episodes, seed,
                                          on_episode=lambda _i, _ok: bar.advance(handle))
    typer.echo(f"recorded {episodes} episodes into {dataset!r}: {successes} succeeded")
