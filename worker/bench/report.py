"""Render reproduction records as docs/results.md tables and a Fig. 6-style learning-curve PNG."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from worker.bench.paper import ALGORITHM_LABELS, TABLE_III, TABLE_IV
from worker.bench.stats import bootstrap_ci, iqm

DISCUSSION_MARK = "<!-- discussion: text below this line is kept when the file is regenerated -->"


@dataclass
class RunRecord:
    """One finished run of the reproduction, as read back from the database."""

    task: str
    algorithm: str
    seed: int
    n_demos: int
    run_id: int
    status: str
    success_rate: float
    mean_reward: float
    std_reward: float
    n_episodes: int
    converged: bool
    convergence_step: int | None
    convergence_wall_s: float | None
    convergence_evals: int | None
    wall_s: float
    eval_every: int
    curve: list[dict] = field(default_factory=list)
    in_comparison: bool = True
    """False for BC ablation runs whose demo count differs from the main comparison's."""


def _mean_std(values: list[float]) -> tuple[float, float]:
    arr = np.asarray(values, dtype=float)
    return (float(arr.mean()), float(arr.std())) if arr.size else (float("nan"), float("nan"))


def _fmt(mean: float, std: float, pct: bool = False) -> str:
    if np.isnan(mean):
        return "–"
    return f"{100 * mean:.1f}% ± {100 * std:.1f}%" if pct else f"{mean:.1f} ± {std:.1f}"


def _convergence_cell(records: list[RunRecord]) -> tuple[str, str]:
    done = [r for r in records if r.converged]
    censored = len(records) - len(done)
    note = f" ({censored}/{len(records)} censored)" if censored else ""
    if not done:
        return f"never{note}", f"never{note}"
    evals = np.median([r.convergence_evals for r in done])
    steps = np.median([r.convergence_step for r in done])
    minutes = np.median([r.convergence_wall_s for r in done]) / 60
    return f"{evals:.0f} evals = {steps:,.0f} steps{note}", f"{minutes:.1f}{note}"


def table_iv(records: list[RunRecord], task: str, algorithms: list[str]) -> str:
    """Table IV for one task: our value and the paper's in each cell."""
    by_algo = defaultdict(list)
    for r in records:
        if r.task == task and r.in_comparison:
            by_algo[r.algorithm].append(r)
    header = "| metric | " + " | ".join(ALGORITHM_LABELS.get(a, a) for a in algorithms) + " |"
    rows = [header, "|---|" + "---|" * len(algorithms)]
    paper = TABLE_IV.get(task, {})
    cells = {"reward": [], "success": [], "best": [], "iters": [], "time": [], "seeds": []}
    for algo in algorithms:
        runs = by_algo.get(algo, [])
        p = paper.get(algo)
        reward = _fmt(*_mean_std([r.mean_reward for r in runs]))
        success = _fmt(*_mean_std([r.success_rate for r in runs]), pct=True)
        if algo == "bc":
            iters, minutes = "N/A", f"{np.median([r.wall_s for r in runs]) / 60:.1f}" if runs else "–"
        else:
            iters, minutes = _convergence_cell(runs) if runs else ("–", "–")
        cells["reward"].append(f"{reward}<br>paper {p[0]:.1f} ± {p[1]:.1f}" if p else reward)
        cells["success"].append(f"{success}<br>paper {p[2]:.1f}% ± {p[3]:.1f}%" if p else success)
        cells["best"].append(_fmt(*_mean_std([max((c["success_rate"] for c in r.curve), default=r.success_rate)
                                               for r in runs]), pct=True))
        cells["iters"].append(f"{iters}<br>paper {p[4] if p and p[4] else 'N/A'}")
        cells["time"].append(f"{minutes}<br>paper {p[5]:g}" if p else minutes)
        cells["seeds"].append(str(len(runs)))
    labels = {"reward": "Mean reward ± std over seeds", "success": "Success rate ± std over seeds",
              "best": "Best evaluation during training ± std (not in the paper)",
              "iters": "Iterations until convergence (median)", "time": "Time until convergence (min)",
              "seeds": "Seeds"}
    for key, label in labels.items():
        rows.append(f"| {label} | " + " | ".join(cells[key]) + " |")
    return "\n".join(rows)


def table_iii(records: list[RunRecord], task: str, demo_counts: list[int]) -> str:
    """Table III for one task: BC over numbers of demonstrations."""
    rows = ["| metric | " + " | ".join(f"{n} traj." for n in demo_counts) + " |",
            "|---|" + "---|" * len(demo_counts)]
    paper = TABLE_III.get(task, {})
    reward_cells, success_cells = [], []
    for n in demo_counts:
        runs = [r for r in records if r.task == task and r.algorithm == "bc" and r.n_demos == n]
        p = paper.get(n)
        reward = _fmt(*_mean_std([r.mean_reward for r in runs]))
        success = _fmt(*_mean_std([r.success_rate for r in runs]), pct=True)
        reward_cells.append(f"{reward}<br>paper {p[0]:.1f} ± {p[1]:.1f}" if p else reward)
        success_cells.append(f"{success}<br>paper {p[2]:.1f}% ± {p[3]:.1f}%" if p else success)
    rows.append("| Mean reward ± std | " + " | ".join(reward_cells) + " |")
    rows.append("| Success rate ± std | " + " | ".join(success_cells) + " |")
    return "\n".join(rows)


def iqm_table(records: list[RunRecord], tasks: list[str], algorithms: list[str]) -> str:
    """Interquartile mean of final success over seeds (x tasks), with a bootstrap 95 % interval."""
    rows = ["| algorithm | runs | IQM success | 95% bootstrap CI |", "|---|---|---|---|"]
    for algo in algorithms:
        values = [r.success_rate for r in records if r.algorithm == algo and r.task in tasks and r.in_comparison]
        if not values:
            continue
        low, high = bootstrap_ci(np.array(values))
        rows.append(f"| {ALGORITHM_LABELS.get(algo, algo)} | {len(values)} | {100 * iqm(np.array(values)):.1f}% "
                    f"| [{100 * low:.1f}%, {100 * high:.1f}%] |")
    return "\n".join(rows)


def plot_curves(records: list[RunRecord], tasks: list[str], algorithms: list[str], out: Path) -> None:
    """Fig. 6-style: evaluation success rate over env steps, mean over seeds with a min-max band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(tasks), figsize=(5.5 * len(tasks), 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for algo in algorithms:
            curves = [r.curve for r in records if r.task == task and r.algorithm == algo and r.curve
                      and r.in_comparison]
            if not curves or algo == "bc":
                continue
            length = min(len(c) for c in curves)
            if not length:
                continue
            steps = np.array([point["step"] for point in curves[0][:length]])
            values = np.array([[point["success_rate"] for point in c[:length]] for c in curves])
            ax.plot(steps, values.mean(axis=0), label=ALGORITHM_LABELS.get(algo, algo))
            ax.fill_between(steps, values.min(axis=0), values.max(axis=0), alpha=0.15)
        bc = [r.success_rate for r in records if r.task == task and r.algorithm == "bc" and r.in_comparison]
        if bc:
            ax.axhline(float(np.mean(bc)), color="gray", linestyle="--", label="BC")
        ax.set_title(f"{task} grasping")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def setup_section(page: str) -> str:
    """The Setup section of an existing results page (kept when only the tables are regenerated)."""
    if "## Setup\n\n" not in page:
        return ""
    return page.split("## Setup\n\n", 1)[1].split("\n\n## ", 1)[0]


def render(records: list[RunRecord], *, tasks: list[str], algorithms: list[str], demo_counts: list[int],
           setup: str, figure: str, previous: str = "") -> str:
    """The whole results page; text after DISCUSSION_MARK in `previous` is carried over."""
    parts = ["# Reproduction of the paper's Tables III and IV", "",
             "Generated by `dexlab bench reproduce` from runs in dexlab's own database; each cell shows ours, "
             "then the paper's figure. Definitions are at the end.", "", "## Setup", "", setup, ""]
    for task in tasks:
        parts += [f"## Table IV: {task} grasping", "", table_iv(records, task, algorithms), ""]
    if demo_counts:
        for task in tasks:
            parts += [f"## Table III: BC over numbers of demonstrations, {task} grasping", "",
                      table_iii(records, task, demo_counts), ""]
    parts += ["## Aggregate over seeds (interquartile mean, stratified bootstrap)", "",
              iqm_table(records, tasks, algorithms), "", "## Learning curves (Fig. 6)", "",
              f"![learning curves]({figure})", "", "## Definitions", "",
              "- **Success rate**: fraction of deterministic-policy evaluation episodes (seeded, fixed per run) in "
              "which the task's success event fired; the ± is the standard deviation over training seeds.",
              "- **Iteration**: one evaluation interval (`eval_every` environment steps). **Convergence**: the first "
              "evaluation at which success reaches θ (`convergence_threshold`, 0.8 by default) and stays at or above "
              "it for 3 consecutive evaluations. Runs that never converge are reported as *censored*, never dropped; "
              "the median is over the converged seeds.",
              "- **Time until convergence**: wall-clock minutes of the run up to that evaluation on this machine "
              "(BC: total training time).",
              "- **IQM**: mean of the middle 50 % of per-run final success rates; interval from 2,000 bootstrap "
              "resamples of the runs.", "", DISCUSSION_MARK]
    kept = previous.split(DISCUSSION_MARK, 1)[1].strip("\n") if DISCUSSION_MARK in previous else ""
    return "\n".join(parts) + ("\n" + kept + "\n" if kept else "\n")
