"""`dexlab bench reproduce`: the paper's comparison on this machine, written to docs/results.md."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import typer

bench_app = typer.Typer(help="Reproduce the paper's comparison.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    """Add the bench commands to `app`."""
    app.add_typer(bench_app, name="bench")


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def _names(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


@bench_app.command("reproduce")
def reproduce(
    tasks: str = typer.Option("bottle", "--tasks", help="Comma-separated: bottle,ball,drill."),
    algorithms: str = typer.Option("bc,ppo,sac,bc-sac,awac,cl-sac", "--algorithms"),
    seeds: str = typer.Option("42,97,215", "--seeds"),
    demos: int = typer.Option(15, "--demos", help="Demonstrations for BC and the BC-initialised methods."),
    ablation: str = typer.Option("5,10,15,30,50", "--ablation", help="BC demo counts (Table III); '' to skip."),
    budget_steps: int = typer.Option(20_000, "--budget-steps", help="Environment steps per RL run."),
    bc_updates: int = typer.Option(3_000, "--bc-updates", help="Gradient updates per BC run."),
    preset: str = typer.Option("fast", "--preset"),
    overrides: str = typer.Option("{}", "--set", help='JSON {"all": {...}, "<algo>": {...}} config overrides.'),
    workers: int = typer.Option(2, "--workers", help="Worker processes to start (0: use running ones)."),
    out: Path = typer.Option(Path("docs/results.md"), "--out"),
) -> None:
    """Record demos via the simulated headset + gateway, train every method as jobs, write the report."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from backend.db.engine import check_database, get_engine
    from worker.bench import reproduce as rp

    opts = rp.ReproduceOptions(tasks=_names(tasks), algorithms=_names(algorithms), seeds=_ints(seeds), demos=demos,
                               ablation=_ints(ablation), budget_steps=budget_steps, bc_updates=bc_updates,
                               preset=preset, overrides=json.loads(overrides), workers=workers)
    check_database(get_engine())
    started = time.monotonic()
    logs = rp.log_dir()
    demo_stats = rp.record_demos(opts, logs, typer.echo)
    procs = rp.start_workers(opts.workers, logs)
    try:
        queued = rp.queue_runs(opts)
        typer.echo(f"queued {len(queued)} runs on {opts.workers or 'the running'} worker(s)")
        with Progress(TextColumn("runs {task.fields[done]}/{task.total}"), BarColumn(), TimeElapsedColumn()) as bar:
            handle = bar.add_task("runs", total=len(queued), done=0)
            rp.wait_for_runs([r for r, _ in queued],
                             lambda done, total, _p: bar.update(handle, completed=done, done=done))
    finally:
        for proc in procs:
            rp.stop_process(proc)
    records = rp.collect(queued, opts)
    elapsed = time.monotonic() - started
    failed = [r for r in records if r.status != "succeeded"]
    setup = "\n".join([
        f"- Command: `dexlab bench reproduce --tasks {tasks} --algorithms {algorithms} --seeds {seeds} "
        f"--demos {demos} --ablation '{ablation}' --budget-steps {budget_steps} --bc-updates {bc_updates} "
        f"--preset {preset} --workers {workers}" + (f" --set '{overrides}'" if overrides != "{}" else "") + "`",
        f"- Machine: {platform.processor() or platform.machine()}, {_cpu_count()} cores, no GPU; "
        f"{opts.workers} worker processes.",
        f"- Budget: {budget_steps:,} environment steps per RL run, {bc_updates:,} updates per BC run, "
        f"preset `{preset}`; seeds {seeds}. Total wall time {elapsed / 60:.1f} min.",
        "- Demonstrations: recorded through the gateway by the simulated headset (`dexlab sim-headset --fast`), "
        "complete and success-labelled episodes only: " + ", ".join(
            f"{t}: {s['usable']} usable" for t, s in demo_stats.items()) + f"; {demos} used per run.",
        f"- Runs: {len(records)}, failed or cancelled: {len(failed)}"
        + (" (" + ", ".join(f"run {r.run_id} {r.algorithm} {r.status}" for r in failed) + ")" if failed else "")
        + ".",
    ])
    _write_report(records, opts, setup, out)
    typer.echo(f"finished in {elapsed / 60:.1f} min")


@bench_app.command("report")
def report(
    tasks: str = typer.Option("bottle", "--tasks"),
    algorithms: str = typer.Option("bc,ppo,sac,bc-sac,awac,cl-sac", "--algorithms"),
    demos: int = typer.Option(15, "--demos"),
    ablation: str = typer.Option("5,10,15,30,50", "--ablation"),
    out: Path = typer.Option(Path("docs/results.md"), "--out"),
) -> None:
    """Regenerate the results page from the reproduction runs already in the database."""
    from backend.db.engine import check_database, get_engine
    from worker.bench import reproduce as rp
    from worker.bench.report import setup_section

    check_database(get_engine())
    opts = rp.ReproduceOptions(tasks=_names(tasks), algorithms=_names(algorithms), demos=demos,
                               ablation=_ints(ablation))
    records = rp.collect(rp.finished_runs(opts), opts)
    if not records:
        typer.secho("error: no finished reproduction runs in this database", err=True, fg="red")
        raise typer.Exit(1)
    setup = setup_section(out.read_text()) if out.exists() else ""
    _write_report(records, opts, setup or f"- Runs: {len(records)} (re-rendered by `dexlab bench report`).", out)


def _write_report(records, opts, setup: str, out: Path) -> None:  # noqa: ANN001
    """Write the results page and its learning-curve figure."""
    from worker.bench.report import plot_curves, render

    figure = out.parent / "results_curves.png"
    plot_curves(records, opts.tasks, opts.algorithms, figure)
    previous = out.read_text() if out.exists() else ""
    out.write_text(render(records, tasks=opts.tasks, algorithms=opts.algorithms,
                          demo_counts=opts.ablation if "bc" in opts.algorithms else [], setup=setup,
                          figure=figure.name, previous=previous))
    typer.echo(f"wrote {out} and {figure}")


def _cpu_count() -> int:
    import os

    return os.cpu_count() or 0
