"""`dexlab bench reproduce | promote | rebase | report`: the paper's comparison, one file per run, then its page."""

from __future__ import annotations

import json
import shlex
import signal
from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from worker.bench.promote import Rebase, Unreproducible

bench_app = typer.Typer(help="Reproduce the paper's comparison.", no_args_is_help=True)

RESULTS_HELP = "Folder of the committed result files (<task>/<run>.json)."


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
    seeds: str = typer.Option("42,97,215,0,1", "--seeds"),
    demos: int = typer.Option(15, "--demos", help="Demonstrations for BC and the BC-initialised methods."),
    ablation: str = typer.Option("5,10,15,30,50", "--ablation", help="BC demo counts (Table III); '' to skip."),
    budget_steps: int = typer.Option(15_000, "--budget-steps", help="Environment steps per RL run."),
    budget_scale: str = typer.Option(
        "sac=5,ppo=5", "--budget-scale",
        help="Per-algorithm multipliers of --budget-steps (bc: of --bc-updates), e.g. sac=5,ppo=5."),
    bc_updates: int = typer.Option(3_000, "--bc-updates", help="Gradient updates per BC run."),
    preset: str = typer.Option("fast", "--preset"),
    overrides: str = typer.Option("{}", "--set", help='JSON {"all": {...}, "<algo>": {...}} config overrides.'),
    variants: list[str] = typer.Option([], "--variant",
                                       help="Named variant LABEL=ALGO[:JSON], e.g. nocl=cl-sac:'{\"cl_weight\": 0}' "
                                            "(repeatable); its files are <algo>-<label>-<seed>.json."),
    final_episodes: int = typer.Option(50, "--final-episodes", min=1, help="Episodes of each final evaluation."),
    spread: bool = typer.Option(True, "--spread/--no-spread",
                                help="Record demos at placements stratified over the region (dataset "
                                     "repro-spread-<task>), or at consecutive reset seeds (repro-<task>)."),
    workers: int = typer.Option(2, "--workers", help="Worker processes to start (0: use running ones)."),
    parallel: int = typer.Option(0, "--parallel", help="Jobs in the queue at once (0: one per worker, at least 1)."),
    force: bool = typer.Option(False, "--force", help="Redo runs whose result file exists and matches."),
    dry_run: bool = typer.Option(False, "--dry-run", help="List what would run and what is skipped, run nothing."),
    results: Path = typer.Option(Path("benchmarks/results"), "--results", help=RESULTS_HELP),
    out: Path = typer.Option(Path("docs/results.md"), "--out", help="Results page rebuilt at the end."),
    write_page: bool = typer.Option(True, "--report/--no-report", help="Rebuild --out from every file at the end."),
) -> None:
    """Train and evaluate every missing run; each run's result file is written as soon as it ends.

    Skips runs whose file matches (same resolved config, final-evaluation size); resumes interrupted runs.
    """
    from worker.bench import plan as pl

    try:
        opts = pl.ReproduceOptions(
            tasks=_names(tasks), algorithms=_names(algorithms), seeds=_ints(seeds), demos=demos,
            ablation=_ints(ablation), budget_steps=budget_steps, budget_scale=pl.parse_scale(budget_scale),
            bc_updates=bc_updates, preset=preset, overrides=json.loads(overrides),
            variants=[pl.parse_variant(v) for v in variants], final_episodes=final_episodes, spread=spread)
        jobs = pl.plan_jobs(opts)
        todo, done = pl.pending(jobs, results, final_episodes, force)
    except ValueError as exc:
        typer.secho(f"error: {exc}", err=True, fg="red")
        raise typer.Exit(2) from None
    typer.echo(f"{len(jobs)} runs: {len(done)} already in {results}/, {len(todo)} to run")
    if dry_run:
        for job in todo:
            unit = "updates" if job.key.algorithm == "bc" else "steps"
            typer.echo(f"run  {job.key.path(results)}  ({job.budget_steps:,} {unit})")
        for job in done:
            typer.echo(f"skip {job.key.path(results)}")
        return
    if todo:
        from backend.db.migrate import upgrade

        upgrade()  # a fresh machine's database has no tables yet; a migrated one is left as it is
    outcomes = _run(todo, opts, results, workers, parallel or max(1, workers), force,
                    _command(tasks, algorithms, seeds, demos, ablation, budget_steps, budget_scale, bc_updates, preset,
                             overrides, variants, final_episodes, spread)) if todo else []
    failed = [o for o in outcomes if o.path is None]
    if write_page:
        _write_page(results, None, out)
    if failed:
        typer.secho(f"{len(failed)} runs did not finish: " + "; ".join(o.error for o in failed), err=True, fg="red")
        raise typer.Exit(1)


def _run(todo, opts, results: Path, workers: int, parallel: int, force: bool, command: str):  # noqa: ANN001, ANN202
    """Record demos, start workers, run the jobs with a progress bar; returns their outcomes."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from backend.db.engine import check_database, get_engine
    from worker.bench import reproduce as rp
    from worker.bench.summary import code_version

    check_database(get_engine())
    code_version()  # the commit of the tree the runs are queued from
    logs = rp.log_dir()
    rp.record_demos(todo, opts, logs, typer.echo)
    _say_recordings(todo, results)
    procs = rp.start_workers(workers, logs)
    signal.signal(signal.SIGTERM, _interrupt)  # a terminated reproduce still stops the workers it started
    try:
        with Progress(TextColumn("runs {task.fields[done]}/{task.total:.0f}"), BarColumn(), TimeElapsedColumn(),
                      TextColumn("left"), TimeRemainingColumn()) as bar:
            handle = bar.add_task("runs", total=len(todo), done=0)

            class Events:
                def event(self, job, message: str) -> None:  # noqa: ANN001
                    bar.console.print(f"{job.key.task} {job.key.label} seed {job.key.seed}"
                                      + (f" {job.key.n_demos} demos" if job.key.role == "ablation" else "")
                                      + f": {message}")

                def progress(self, finished: int, total: int, active: float) -> None:
                    bar.update(handle, completed=finished + active, done=finished)

            return rp.run_jobs(todo, root=results, final_episodes=opts.final_episodes, parallel=parallel,
                               command=command, events=Events(), reuse_finished=not force)
    except KeyboardInterrupt:
        typer.secho("interrupted: written files stay; the same command resumes (queued runs are picked up again)",
                    err=True, fg="yellow")
        raise typer.Exit(130) from None
    finally:
        for proc in procs:
            rp.stop_process(proc)


def _say_recordings(todo, results: Path) -> None:  # noqa: ANN001 - list[Job]
    """Print which recording this machine's demos are, against the committed files' (D26)."""
    from worker.bench.recordings import local_digests, recording_notes
    from worker.bench.results import load_results

    for line in recording_notes(local_digests(todo), load_results(results)):
        typer.secho(line, fg="yellow" if line.startswith("note:") else None)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _command(tasks: str, algorithms: str, seeds: str, demos: int, ablation: str, budget_steps: int,
             budget_scale: str, bc_updates: int, preset: str, overrides: str, variants: list[str],
             final_episodes: int, spread: bool = True) -> str:
    """The reproduce command line that determines a result file's content (not workers or paths)."""
    args = ["--tasks", tasks, "--algorithms", algorithms, "--seeds", seeds, "--demos", str(demos), "--ablation",
            ablation, "--budget-steps", str(budget_steps), "--budget-scale", budget_scale, "--bc-updates",
            str(bc_updates), "--preset", preset, "--final-episodes", str(final_episodes)]
    if overrides.strip() not in ("", "{}"):
        args += ["--set", overrides]
    for variant in variants:
        args += ["--variant", variant]
    if not spread:
        args.append("--no-spread")
    return "dexlab bench reproduce " + shlex.join(args)


@bench_app.command("promote")
def promote(
    variant: str = typer.Argument(..., help="Variant label whose files become the preset's, e.g. negdetach."),
    algorithm: str = typer.Option(..., "--algorithm", help="The variant's algorithm, e.g. cl-sac."),
    keep_old_as: str = typer.Option("", "--keep-old-as",
                                    help="Variant label for the preset's old files (kept with the overrides "
                                         "that reproduce them); needed when such files exist."),
    tasks: str = typer.Option("", "--tasks", help="Only these tasks (default: every task)."),
    dry_run: bool = typer.Option(False, "--dry-run", help="Check and list the renames, change nothing."),
    results: Path = typer.Option(Path("benchmarks/results"), "--results", help=RESULTS_HELP),
) -> None:
    """Rename a variant's result files to the preset's, after the preset adopted the variant's values.

    Refuses, changing nothing, unless every file is exactly what `dexlab bench reproduce` now runs for the
    preset. Run `dexlab bench report` afterwards.
    """
    from worker.bench.promote import apply_promotion, plan_promotions, plan_rebases

    label = keep_old_as or None
    try:
        promotions = plan_promotions(results, algorithm, variant, label, _names(tasks) or None)
        rebases, unreproducible = plan_rebases(results, algorithm, _names(tasks) or None, skip_variant=variant)
    except ValueError as exc:
        typer.secho(f"error: {exc}", err=True, fg="red")
        raise typer.Exit(2) from None
    for p in promotions:
        kept = f" (old file kept as {p.kept_as}, overrides {json.dumps(p.kept_overrides)})" if p.kept_as else ""
        if p.variant_file is None:
            typer.echo(f"{'would keep' if dry_run else 'kept'} {p.preset_file} as {p.kept_as}, overrides "
                       f"{json.dumps(p.kept_overrides)} (no {variant} file replaces it)")
        else:
            typer.echo(f"{'would promote' if dry_run else 'promoted'} {p.variant_file} -> {p.preset_file}{kept}")
        if not dry_run:
            apply_promotion(p, results)
    _rebase(rebases, unreproducible, results, dry_run)


@bench_app.command("rebase")
def rebase(
    algorithm: str = typer.Option(..., "--algorithm", help="The algorithm whose variant files to check, e.g. awac."),
    tasks: str = typer.Option("", "--tasks", help="Only these tasks (default: every task)."),
    dry_run: bool = typer.Option(False, "--dry-run", help="List the new overrides, change nothing."),
    results: Path = typer.Option(Path("benchmarks/results"), "--results", help=RESULTS_HELP),
) -> None:
    """Give each variant file the overrides that reproduce it under the current preset, after a preset change.

    A variant's overrides are relative to the preset it ran under; when the preset changes, the fields it
    changed are added to them (the file's results are untouched). `dexlab bench promote` does this too.
    """
    from worker.bench.promote import plan_rebases

    rebases, unreproducible = plan_rebases(results, algorithm, _names(tasks) or None)
    _rebase(rebases, unreproducible, results, dry_run)


def _rebase(rebases: list[Rebase], unreproducible: list[Unreproducible], results: Path, dry_run: bool) -> None:
    from worker.bench.promote import apply_rebase

    for r in rebases:
        typer.echo(f"{'would rebase' if dry_run else 'rebased'} {r.file}: overrides {json.dumps(r.overrides)}")
        if not dry_run:
            apply_rebase(r, results)
    for u in unreproducible:
        typer.echo(f"left {u.file} as it is: {u.reason}")


@bench_app.command("report")
def report(
    results: Path = typer.Option(Path("benchmarks/results"), "--results", help=RESULTS_HELP),
    tasks: str = typer.Option("", "--tasks", help="Only these tasks (default: every task with result files)."),
    out: Path = typer.Option(Path("docs/results.md"), "--out"),
) -> None:
    """Rebuild the results page from the result files alone (no database); the discussion section is kept."""
    _write_page(results, _names(tasks) or None, out)


def _write_page(results: Path, tasks: list[str] | None, out: Path) -> None:
    from worker.bench.report import write_report
    from worker.bench.results import load_results

    try:
        runs = load_results(results, tasks)
    except ValueError as exc:
        typer.secho(f"error: {exc}", err=True, fg="red")
        raise typer.Exit(2) from None
    if not runs:
        typer.secho(f"error: no result files under {results}/", err=True, fg="red")
        raise typer.Exit(1)
    figure = write_report(runs, out, results)
    typer.echo(f"wrote {out} and {figure} from {len(runs)} result files")
