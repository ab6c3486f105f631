"""Render docs/results.md from result files alone: Tables III and IV, IQM, the contrastive ablation, setup."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from worker.bench.paper import ALGORITHM_LABELS, TABLE_III, TABLE_IV
from worker.bench.results import RunSummary, is_stale, task_revision
from worker.bench.stats import bootstrap_ci, iqm, stratified_bootstrap_ci
from worker.learn.evaluation import wilson_interval

DISCUSSION_MARK = "<!-- discussion: text below this line is kept when the file is regenerated -->"
TASK_ORDER = ("bottle", "ball", "drill")
ALGORITHM_ORDER = ("bc", "ppo", "sac", "bc-sac", "awac", "cl-sac")
TASK_TITLES = {"bottle": "bottle grasping", "ball": "deformable ball grasping", "drill": "drill grasping"}


def label(run: RunSummary) -> str:
    """The algorithm, or algorithm-variant, of a run."""
    return run.key.label


def display(name: str) -> str:
    """The paper's name of an algorithm label (variants keep their label)."""
    return ALGORITHM_LABELS.get(name, name)


STALE_MARK = "†"
"""Marks a cell or row with an outdated run (redone by the next `dexlab bench reproduce`)."""


def other_demos(run: RunSummary) -> bool:
    """True when the run learned from a dataset recorded otherwise than `dexlab bench reproduce` records now."""
    from worker.bench.plan import ReproduceOptions, dataset_base, without_revision

    return run.dataset is not None and without_revision(run.dataset) != dataset_base(ReproduceOptions(), run.task)


def outdated(run: RunSummary) -> bool:
    """Made on an older revision of its task, or from demonstrations recorded another way."""
    return is_stale(run) or other_demos(run)


def stale_mark(runs: Iterable[RunSummary]) -> str:
    """STALE_MARK when any of `runs` is outdated, else ""."""
    return STALE_MARK if any(outdated(r) for r in runs) else ""


def _ordered(names: Iterable[str], order: tuple[str, ...]) -> list[str]:
    names = set(names)
    return [n for n in order if n in names] + sorted(names - set(order))


def tasks_of(runs: list[RunSummary]) -> list[str]:
    """Tasks present, in the paper's order."""
    return _ordered((r.task for r in runs), TASK_ORDER)


def comparison(runs: list[RunSummary], task: str, variants: bool = False) -> dict[str, list[RunSummary]]:
    """Comparison runs of `task` by label (variants only when asked), in the paper's order, seeds sorted."""
    groups: dict[str, list[RunSummary]] = defaultdict(list)
    for r in sorted(runs, key=lambda r: r.seed):
        if r.task == task and r.role == "comparison" and (variants or r.variant is None):
            groups[label(r)].append(r)
    return {name: groups[name] for name in _ordered(groups, ALGORITHM_ORDER)}


def _mean_std(values: list[float], pct: bool = False) -> str:
    if not values:
        return "–"
    mean, std = float(np.mean(values)), float(np.std(values))
    return f"{100 * mean:.1f}% ± {100 * std:.1f}%" if pct else f"{mean:.1f} ± {std:.1f}"


def _iqm_cell(values: list[float]) -> str:
    if not values:
        return "–"
    low, high = bootstrap_ci(np.array(values))
    return f"{100 * iqm(np.array(values)):.1f}% [{100 * low:.1f}, {100 * high:.1f}]"


def _pooled(runs: list[RunSummary]) -> str:
    k, n = sum(r.final.successes for r in runs), sum(r.final.n_episodes for r in runs)
    low, high = wilson_interval(k, n)
    return f"{k}/{n} ({100 * low:.0f}–{100 * high:.0f}%)" if n else "–"


def _curve_extreme(runs: list[RunSummary], pick: Callable[[list[float]], float]) -> str:
    return _mean_std([pick([p.success_rate for p in r.evaluations]) for r in runs if r.evaluations], pct=True)


def actor_start_step(run: RunSummary) -> int | None:
    """The env step at which a BC-initialised actor starts to update (None for other algorithms)."""
    cfg = run.config
    if "critic_warmup_updates" not in cfg or "bc_updates" not in cfg:
        return None
    return int(cfg["learning_starts"] + cfg["critic_warmup_updates"] / max(1, cfg["updates_per_step"]))


def drop_below_start(run: RunSummary) -> float | None:
    """How far the worst evaluation after the actor starts falls below the last one before it (>= 0)."""
    start = actor_start_step(run)
    before = [p.success_rate for p in run.evaluations if start is not None and p.step < start]
    after = [p.success_rate for p in run.evaluations if start is not None and p.step > start]
    return max(0.0, before[-1] - min(after)) if before and after else None


def _worst_drop(runs: list[RunSummary]) -> str:
    drops = [(d, r.seed) for r in runs if (d := drop_below_start(r)) is not None]
    if not drops:
        return "N/A"
    worst, seed = max(drops)
    return f"{100 * worst:.0f} points (seed {seed})" if worst else "none"


def _budget(runs: list[RunSummary]) -> str:
    unit = "updates" if runs and runs[0].algorithm == "bc" else "steps"
    return " / ".join(f"{b:,} {unit}" for b in sorted({r.budget_steps for r in runs})) or "–"


def _convergence(runs: list[RunSummary]) -> tuple[str, str]:
    done = [r.convergence for r in runs if r.convergence.converged]
    censored = len(runs) - len(done)
    note = f" ({censored}/{len(runs)} censored)" if censored else ""
    if not done:
        return f"never{note}", f"never{note}"
    evals = np.median([c.evaluations or 0 for c in done])
    steps = np.median([c.step or 0 for c in done])
    minutes = np.median([c.wall_s or 0.0 for c in done]) / 60
    return f"{evals:.0f} evals = {steps:,.0f} steps{note}", f"{minutes:.1f}{note}"


def table_iv(runs: list[RunSummary], task: str) -> str:
    """Table IV for one task: our value, then the paper's, in each cell."""
    groups = comparison(runs, task)
    paper = TABLE_IV.get(task, {})
    rows: dict[str, list[str]] = defaultdict(list)
    for name, group in groups.items():
        p = paper.get(name)
        rows["Budget per run"].append(_budget(group))
        reward, success = _mean_std([r.final.mean_reward for r in group]), _mean_std(
            [r.final.success_rate for r in group], pct=True)
        rows["Mean reward ± std over seeds"].append(f"{reward}<br>paper {p[0]:.1f} ± {p[1]:.1f}" if p else reward)
        rows["Success rate ± std over seeds"].append(f"{success}<br>paper {p[2]:.1f}% ± {p[3]:.1f}%" if p else success)
        rows["IQM success [95% bootstrap CI]"].append(_iqm_cell([r.final.success_rate for r in group]))
        rows["Final-evaluation successes, pooled (Wilson 95%)"].append(_pooled(group))
        rows["Best evaluation during training ± std"].append(_curve_extreme(group, max))
        rows["Lowest evaluation during training ± std"].append(_curve_extreme(group, min))
        rows["Worst drop below the BC start once the actor moves"].append(_worst_drop(group))
        if name == "bc":
            iters, minutes = "N/A", f"{np.median([r.wall_s for r in group]) / 60:.1f}"
        else:
            iters, minutes = _convergence(group)
        rows["Iterations until convergence (median)"].append(f"{iters}<br>paper {p[4] if p and p[4] else 'N/A'}")
        rows["Time until convergence (min)"].append(f"{minutes}<br>paper {p[5]:g}" if p else minutes)
        rows["Training wall time per run (median, min)"].append(f"{np.median([r.wall_s for r in group]) / 60:.1f}")
        rows["Seeds"].append(", ".join(str(r.seed) for r in group))
    header = ["| metric | " + " | ".join(display(n) + stale_mark(g) for n, g in groups.items()) + " |",
              "|---|" + "---|" * len(groups)]
    return "\n".join(header + [f"| {key} | " + " | ".join(cells) + " |" for key, cells in rows.items()])


def table_iii(runs: list[RunSummary], task: str) -> str | None:
    """Table III for one task: BC over numbers of demonstrations (None without BC runs)."""
    by_demos: dict[int, list[RunSummary]] = defaultdict(list)
    for r in runs:
        if r.task == task and r.algorithm == "bc" and r.variant is None and r.n_demos:
            by_demos[r.n_demos].append(r)
    if not by_demos:
        return None
    counts = sorted(by_demos)
    paper = TABLE_III.get(task, {})
    reward, success, seeds = [], [], []
    for n in counts:
        group, p = by_demos[n], paper.get(n)
        cell_r, cell_s = _mean_std([r.final.mean_reward for r in group]), _mean_std(
            [r.final.success_rate for r in group], pct=True)
        reward.append(f"{cell_r}<br>paper {p[0]:.1f} ± {p[1]:.1f}" if p else cell_r)
        success.append(f"{cell_s}<br>paper {p[2]:.1f}% ± {p[3]:.1f}%" if p else cell_s)
        seeds.append(str(len(group)))
    return "\n".join(["| metric | " + " | ".join(f"{n} traj.{stale_mark(by_demos[n])}" for n in counts) + " |",
                      "|---|" + "---|" * len(counts),
                      "| Mean reward ± std | " + " | ".join(reward) + " |",
                      "| Success rate ± std | " + " | ".join(success) + " |",
                      "| Seeds | " + " | ".join(seeds) + " |"])


def iqm_table(runs: list[RunSummary], tasks: list[str]) -> str:
    """IQM of final success per task and over all tasks (stratified bootstrap over tasks), every label."""
    per_task = {task: comparison(runs, task, variants=True) for task in tasks}
    names = _ordered({n for groups in per_task.values() for n in groups}, ALGORITHM_ORDER)
    rows = ["| algorithm | runs | " + " | ".join(tasks) + " | all tasks |", "|---|---|" + "---|" * (len(tasks) + 1)]
    for name in names:
        strata = [[r.final.success_rate for r in per_task[t].get(name, [])] for t in tasks]
        pooled = [v for s in strata for v in s]
        low, high = stratified_bootstrap_ci(strata)
        total = f"{100 * iqm(np.array(pooled)):.1f}% [{100 * low:.1f}, {100 * high:.1f}]"
        marked = display(name) + stale_mark(r for t in tasks for r in per_task[t].get(name, []))
        rows.append(f"| {marked} | {len(pooled)} | " + " | ".join(_iqm_cell(s) for s in strata)
                    + f" | {total} |")
    return "\n".join(rows)


def ablation_table(runs: list[RunSummary], task: str) -> str | None:
    """The contrastive ablation of one task: BC+SAC, CL-SAC and every named variant (None without variants)."""
    groups = comparison(runs, task, variants=True)
    names = [n for n in ("bc-sac", "cl-sac") if n in groups] + [n for n in groups if groups[n][0].variant]
    if not any(groups[n][0].variant for n in names):
        return None
    rows = ["| run | differs from its algorithm by | seeds | final success ± std | IQM [95% CI] | pooled (Wilson) "
            "| best eval | lowest eval |", "|---|---|---|---|---|---|---|---|"]
    for name in names:
        group = groups[name]
        change = f"`{json.dumps(group[0].variant_overrides, sort_keys=True)}`" if group[0].variant else "–"
        rates = [r.final.success_rate for r in group]
        rows.append(f"| {display(name)}{stale_mark(group)} | {change} | {len(group)} "
                    f"| {_mean_std(rates, pct=True)} | {_iqm_cell(rates)} "
                    f"| {_pooled(group)} | {_curve_extreme(group, max)} | {_curve_extreme(group, min)} |")
    return "\n".join(rows)


def paired_ablation_table(runs: list[RunSummary]) -> str | None:
    """CL-SAC's preset files against each BC+SAC group, seed by seed, where both learned from one recording
    (same `dataset_digest`): the ablation with the demos and the BC start held equal (None without a pair)."""
    rows = ["| task | BC+SAC run | pairs | seeds: CL-SAC vs BC+SAC | CL-SAC mean | BC+SAC mean | difference "
            "| CL-SAC ahead / level / behind |", "|---|---|---|---|---|---|---|---|"]
    for task in tasks_of(runs):
        groups = comparison(runs, task, variants=True)
        ours = {(r.seed, r.dataset_digest): r for r in groups.get("cl-sac", []) if r.dataset_digest}
        for name in (n for n in groups if n == "bc-sac" or n.startswith("bc-sac-")):
            pairs = [(ours[(r.seed, r.dataset_digest)], r) for r in groups[name] if (r.seed, r.dataset_digest) in ours]
            if not pairs:
                continue
            diffs = [a.final.success_rate - b.final.success_rate for a, b in pairs]
            seeds = ", ".join(f"{a.seed}: {100 * a.final.success_rate:.0f} vs {100 * b.final.success_rate:.0f}"
                              for a, b in pairs)
            rows.append(f"| {task} | {display(name)} | {len(pairs)} | {seeds} "
                        f"| {100 * np.mean([a.final.success_rate for a, _ in pairs]):.1f}% "
                        f"| {100 * np.mean([b.final.success_rate for _, b in pairs]):.1f}% "
                        f"| {100 * np.mean(diffs):+.1f} points "
                        f"| {sum(d > 0 for d in diffs)} / {sum(d == 0 for d in diffs)} / {sum(d < 0 for d in diffs)} |")
    return "\n".join(rows) if len(rows) > 2 else None


def runs_table(runs: list[RunSummary]) -> str:
    """One row per comparison run and variant: its evaluation curve, final evaluation and dip, per seed."""
    rows = ["| task | run | seed | evaluations during training | final (Wilson 95%) | collisions | dropped | drop "
            "below BC start | training min |", "|---|---|---|---|---|---|---|---|---|"]
    for task in tasks_of(runs):
        for name, group in comparison(runs, task, variants=True).items():
            for r in sorted(group, key=lambda r: r.seed):
                curve = " / ".join(f"{100 * p.success_rate:.0f}" for p in r.evaluations) or "–"
                low, high = wilson_interval(r.final.successes, r.final.n_episodes)
                drop, dropped = drop_below_start(r), r.final.dropped_rate
                rows.append(f"| {task} | {display(name)}{stale_mark([r])} | {r.seed} | {curve} "
                            f"| {100 * r.final.success_rate:.0f}% "
                            f"({100 * low:.0f}–{100 * high:.0f}) | {100 * r.final.collision_rate:.0f}% | "
                            f"{'–' if dropped is None else f'{100 * dropped:.0f}%'} | "
                            f"{'–' if drop is None else f'{100 * drop:.0f}'} | {r.wall_s / 60:.1f} |")
    return "\n".join(rows)


def mixed_configs(runs: list[RunSummary]) -> list[str]:
    """`task label (fields)` for every comparison group whose seeds ran with different configs."""
    found = []
    for task in tasks_of(runs):
        for name, group in comparison(runs, task, variants=True).items():
            fields = sorted({k for r in group for k in r.config})
            differ = [k for k in fields if len({json.dumps(r.config.get(k), sort_keys=True) for r in group}) > 1]
            if differ:
                found.append(f"{task} {name} ({', '.join(differ)})")
    return found


def recordings_lines(runs: list[RunSummary]) -> list[str]:
    """One line saying which files share a recording (`dataset_digest`), when any file names one."""
    named = [r for r in runs if r.dataset_digest]
    if not named:
        return []
    per_dataset: dict[str, dict[str, int]] = {}
    for r in named:
        counts = per_dataset.setdefault(r.dataset or "?", {})
        counts[r.dataset_digest] = counts.get(r.dataset_digest, 0) + 1
    parts = [f"`{name}`: " + ", ".join(f"`{digest[:8]}` {n} files" for digest, n in sorted(counts.items()))
             for name, counts in sorted(per_dataset.items())]
    older = sum(1 for r in runs if r.dataset and not r.dataset_digest)
    return ["- Recordings (digest of the demonstrations, files that share one are paired): " + "; ".join(parts)
            + (f"; {older} older files name none" if older else "") + "."]


def setup_section(runs: list[RunSummary], root: Path) -> str:
    """Where the numbers come from: files, commands, budgets, evaluation, code and machines."""
    per_task = ", ".join(f"{t}: {sum(r.task == t for r in runs)}" for t in tasks_of(runs))
    budgets = []
    for name in _ordered({label(r) for r in runs}, ALGORITHM_ORDER):
        group = [r for r in runs if label(r) == name and r.role == "comparison"]
        if group:
            budgets.append(f"{display(name)} {_budget(group)}")
    configs = [r.config for r in runs]
    periodic = sorted({(int(c.get("eval_every", 0)), int(c.get("eval_episodes", 0))) for c in configs})
    commits = sorted({(r.code.commit[:10], r.code.dirty) for r in runs})
    machines = sorted({f"{r.machine.processor}, {r.machine.cores} cores" for r in runs})
    finished = sorted(r.finished_at for r in runs if r.finished_at)
    wall = [r.wall_s for r in runs]
    mixed = mixed_configs(runs)
    stale = [r for r in runs if is_stale(r)]
    stale_tasks = sorted({r.task for r in stale})
    recorded_otherwise = [r for r in runs if other_demos(r)]
    lines = [
        f"- Source: {len(runs)} result files under `{root}/` ({per_task}); this page is rebuilt from them alone "
        "by `dexlab bench report`, and `dexlab bench reproduce` adds the runs that are missing.",
        *(f"- Command: `{c}`" for c in sorted({r.command for r in runs})),
        f"- Preset: {', '.join(sorted({f'`{r.preset}`' for r in runs}))}; seeds "
        f"{', '.join(str(s) for s in sorted({r.seed for r in runs}))}.",
        "- Budget per run: " + "; ".join(budgets) + ".",
        f"- Final evaluation: {' / '.join(str(n) for n in sorted({r.final_episodes for r in runs}))} seeded episodes "
        "of the deterministic exported policy, as its own job; during training: "
        + ", ".join(f"every {e:,} steps over {n} episodes" for e, n in periodic) + ".",
        "- Demonstrations: datasets " + ", ".join(sorted({f"`{r.dataset}`" for r in runs if r.dataset}))
        + " (recorded through the gateway by the simulated headset where they held too few); complete, "
        "success-labelled episodes only.",
        *([f"- {STALE_MARK} **{len(stale)} files are from an older revision of their task** ("
           + ", ".join(f"{t}: revision {sorted({r.task_revision for r in stale if r.task == t})} of "
                       f"{task_revision(t)}" for t in stale_tasks)
           + "; docs/sim.md says what changed): cells and rows with their runs carry the mark, and "
           "`dexlab bench reproduce` redoes them."] if stale else []),
        *([f"- {STALE_MARK} **{len(recorded_otherwise)} files learned from demonstrations recorded another way** "
           "(datasets " + ", ".join(sorted({f"`{r.dataset}`" for r in recorded_otherwise})) + "; `dexlab bench "
           "reproduce` now records stratified placements, `sim-headset --spread`): marked too, and redone."]
          if recorded_otherwise else []),
        *recordings_lines(runs),
        ("- **Seeds ran with different configs**: " + "; ".join(mixed) + "." if mixed else
         "- Within each task and algorithm, every seed ran with the same config."),
        "- Code: " + ", ".join(f"`{c}`" + (" with uncommitted changes" if d else "") for c, d in commits)
        + "; machines: " + "; ".join(machines) + ".",
        f"- Written {finished[0][:10] if finished else '?'} to {finished[-1][:10] if finished else '?'}; training "
        f"wall time {sum(wall) / 3600:.1f} h in all, median {np.median(wall) / 60:.1f} min per run.",
    ]
    return "\n".join(lines)


def render(runs: list[RunSummary], *, root: Path, figure: str, previous: str = "",
           diagnostics: str | None = None) -> str:
    """The whole results page; text after DISCUSSION_MARK in `previous` is carried over."""
    tasks = tasks_of(runs)
    parts = ["# Reproduction of the paper's Tables III and IV", "",
             f"Generated by `dexlab bench report` from the committed result files in `{root}/` (one JSON file per "
             "run). Each cell shows ours, then the paper's figure; definitions are at the end.", "", "## Setup", "",
             setup_section(runs, root), ""]
    for task in tasks:
        parts += [f"## Table IV: {TASK_TITLES.get(task, task)}", "", table_iv(runs, task), ""]
    for task in tasks:
        table = table_iii(runs, task)
        if table:
            parts += [f"## Table III: BC over numbers of demonstrations, {TASK_TITLES.get(task, task)}", "", table, ""]
    ablations = [(task, ablation_table(runs, task)) for task in tasks]
    paired = paired_ablation_table(runs)
    if any(table for _, table in ablations) or paired:
        parts += ["## Contrastive ablation", ""]
        if paired:
            parts += ["### Paired on one recording", "",
                      "CL-SAC's preset files against each BC+SAC run of the same seed that learned from the same "
                      "demonstrations (same `dataset_digest`, so the same BC start); final success over each file's "
                      "final evaluation.", "", paired, ""]
        parts += ["CL-SAC against BC+SAC and the named variants, same seeds and budget; a variant's overrides are "
                  "applied on top of its algorithm's config.", ""]
        for task, table in ablations:
            if table:
                parts += [f"### {TASK_TITLES.get(task, task)}", "", table, ""]
    parts += ["## Every run", "", "Success in % of each periodic evaluation, then the final evaluation of the exported "
              "policy; *dropped*: its final episodes that lifted the object 2 cm or more and still failed (a grasp "
              "that did not hold; – for files written before it was recorded); the drop is the last evaluation "
              "before the actor moves minus the lowest after it (points).",
              "", runs_table(runs), ""]
    parts += ["## Aggregate over seeds and tasks (interquartile mean, stratified bootstrap)", "",
              iqm_table(runs, tasks), "", "## Learning curves (Fig. 6)", "",
              "Evaluation success over environment steps, mean over seeds with a min-max band (steps where every "
              "seed evaluated); each method's preset runs (named variants: the *Every run* table and the method "
              "notes).", "", f"![learning curves]({figure})", ""]
    if diagnostics:
        parts += ["## Training diagnostics", "",
                  "Training metrics from the result files (bucket means), mean over seeds: training-episode success, "
                  "the deterministic policy's MSE to the demo actions, the entropy temperature, Q, then every other "
                  "`diag/` metric.", "", f"![training diagnostics]({diagnostics})", ""]
    parts += ["## Definitions", "",
              "- **Success rate**: fraction of the final evaluation's deterministic-policy episodes (seeded, fixed "
              "per run) in which the task's success event fired; the ± is the standard deviation over seeds. "
              "**Pooled**: all seeds' final-evaluation episodes together, with the 95% Wilson interval.",
              "- **Best / lowest evaluation during training**: the highest and lowest success of the periodic "
              "evaluations (fewer episodes than the final one), averaged over seeds; a lowest far below BC is a "
              "collapse.",
              "- **Worst drop below the BC start once the actor moves** (BC+SAC, CL-SAC): the last evaluation before "
              "the actor starts updating (`learning_starts` + `critic_warmup_updates` / `updates_per_step` steps) "
              "minus the lowest one after it, worst seed; issue 13's bar is at most 10 points. The drop is noisy: "
              "with 20-episode evaluations a policy that never changes, at 50-80 % success, drops by more than 10 "
              "points in 51-57 % of runs, and by more than 30 points in 3-9 % "
              "(`python benchmarks/finetune_diagnostics.py drop-noise`).",
              "- **Iteration**: one evaluation interval (`eval_every` environment steps). **Convergence**: the first "
              "evaluation at which success reaches θ (`convergence_threshold`, 0.8 by default) and stays at or above "
              "it for 3 consecutive evaluations. Runs that never converge are reported as *censored*, never dropped; "
              "the median is over the converged seeds.",
              "- **Time until convergence**: wall-clock minutes of the run up to that evaluation on the machine that "
              "trained it (BC: total training time).",
              "- **IQM**: mean of the middle 50 % of per-run final success rates; 95% interval from 2,000 bootstrap "
              "resamples of the runs, resampled within each task (stratified) for the all-tasks column.", "",
              DISCUSSION_MARK]
    kept = previous.split(DISCUSSION_MARK, 1)[1].strip("\n") if DISCUSSION_MARK in previous else ""
    return "\n".join(parts) + ("\n" + kept + "\n" if kept else "\n")


def write_report(runs: list[RunSummary], out: Path, root: Path) -> Path:
    """Write the results page and its learning-curve figure beside it; returns the figure's path."""
    from worker.bench.curves import plot_curves, plot_diagnostics

    figure, diagnostics = out.parent / "results_curves.png", out.parent / "results_diagnostics.png"
    plot_curves(runs, tasks_of(runs), figure)
    has_diagnostics = plot_diagnostics(runs, tasks_of(runs), diagnostics)
    previous = out.read_text() if out.exists() else ""
    out.write_text(render(runs, root=root, figure=figure.name, previous=previous,
                          diagnostics=diagnostics.name if has_diagnostics else None))
    return figure
