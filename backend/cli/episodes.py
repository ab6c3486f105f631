"""`dexlab episodes list|show|export`: recorded demonstrations, read straight from the database."""

from __future__ import annotations

import json
from pathlib import Path

import typer

episodes_app = typer.Typer(help="Recorded teleop episodes.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    """Add the `episodes` command group to `app`."""
    app.add_typer(episodes_app, name="episodes")


def _row(e) -> dict:  # noqa: ANN001
    return {"id": e.id, "dataset": e.dataset.name, "task": e.task, "status": e.status, "label": e.label,
            "steps": e.num_steps, "hand_frames": e.num_hand_frames, "sim_success": e.sim_success,
            "operator": e.operator, "started_at": e.started_at.isoformat() if e.started_at else None}


@episodes_app.command("list")
def list_episodes(dataset: str = typer.Option("", "--dataset", help="Only this dataset."),
                  as_json: bool = typer.Option(False, "--json", help="Print as JSON.")) -> None:
    """List episodes, newest last."""
    from sqlalchemy import select

    from backend.db.engine import check_database, get_engine, session_scope
    from backend.db.models import Dataset, Episode

    check_database(get_engine())
    with session_scope() as session:
        query = select(Episode).join(Dataset).order_by(Episode.id)
        if dataset:
            query = query.where(Dataset.name == dataset)
        rows = [_row(e) for e in session.scalars(query)]
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("id", "dataset", "task", "status", "label", "steps", "frames", "sim ok", "operator")
    for r in rows:
        table.add_row(str(r["id"]), r["dataset"], r["task"], r["status"], r["label"], str(r["steps"]),
                      str(r["hand_frames"]), {True: "yes", False: "no", None: "-"}[r["sim_success"]], r["operator"])
    Console().print(table)


@episodes_app.command("show")
def show(episode_id: int = typer.Argument(..., help="Episode id."),
         as_json: bool = typer.Option(False, "--json", help="Print as JSON.")) -> None:
    """Show one episode: metadata and the shape of every stored array."""
    from sqlalchemy import select

    from backend.db.engine import check_database, get_engine, session_scope
    from backend.db.models import Episode, EpisodeArray

    check_database(get_engine())
    with session_scope() as session:
        episode = session.get(Episode, episode_id)
        if episode is None:
            typer.secho(f"error: no episode {episode_id}", err=True, fg="red")
            raise typer.Exit(1)
        info = {**_row(episode), "notes": episode.notes, "meta": episode.meta,
                "arrays": {name: {"dtype": dtype, "shape": shape} for name, dtype, shape in session.execute(
                    select(EpisodeArray.name, EpisodeArray.dtype, EpisodeArray.shape)
                    .where(EpisodeArray.episode_id == episode_id).order_by(EpisodeArray.name))}}
    if as_json:
        typer.echo(json.dumps(info, indent=2, default=str))
        return
    for key, value in info.items():
        if key != "arrays":
            typer.echo(f"{key:<12} {value}")
    for name, spec in info["arrays"].items():
        typer.echo(f"  {name:<24} {spec['dtype']:<8} {tuple(spec['shape'])}")


@episodes_app.command("export")
def export(dataset: str = typer.Option(..., "--dataset", help="Dataset to export."),
           fmt: str = typer.Option("lerobot", "--format", help="lerobot (directory) or robomimic (HDF5 file)."),
           out: Path = typer.Option(..., "--out", help="Output directory (lerobot) or .hdf5 file (robomimic)."),
           labels: str = typer.Option("success,failure,unlabelled", "--labels",
                                      help="Comma-separated labels to include (aborted episodes never are).")) -> None:
    """Export a dataset's complete episodes to LeRobot v3 or robomimic."""
    from backend.db.engine import check_database, get_engine, session_scope
    from backend.exports import export_lerobot, export_robomimic

    exporters = {"lerobot": export_lerobot, "robomimic": export_robomimic}
    if fmt not in exporters:
        typer.secho(f"error: unknown format {fmt!r}; choose one of {', '.join(exporters)}", err=True, fg="red")
        raise typer.Exit(2)
    check_database(get_engine())
    with session_scope() as session:
        try:
            counts = exporters[fmt](session, dataset, out, labels=[s.strip() for s in labels.split(",") if s.strip()])
        except (LookupError, ValueError) as exc:
            typer.secho(f"error: {exc}", err=True, fg="red")
            raise typer.Exit(1) from None
    typer.echo(f"exported {counts['episodes']} episodes ({counts['frames']} frames) of {dataset!r} to {out} ({fmt})")
