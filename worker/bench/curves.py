"""Figures from result files: Fig. 6-style evaluation success, and training diagnostics, over environment steps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from worker.bench.report import TASK_TITLES, comparison, display
from worker.bench.results import RunSummary

DIAGNOSTIC_KEYS = ("charts/success_rate", "diag/demo_mse", "losses/alpha", "values/q_mean")
"""Shown first in the diagnostics figure; every other `diag/` metric in the files follows."""
MAX_PANELS = 8


def plotted_groups(runs: list[RunSummary], task: str) -> dict[str, list[RunSummary]]:
    """The groups the figures draw for `task`: each method's preset runs, no named variants.

    Variants have their own paired tables on the page; drawn here they hid the methods (40-odd lines).
    """
    return comparison(runs, task)


def mean_curve(runs: list[RunSummary]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, min, max) of evaluation success over the steps every run evaluated at."""
    by_step = [{p.step: p.success_rate for p in r.evaluations} for r in runs]
    common = sorted(set.intersection(*(set(d) for d in by_step))) if runs else []
    steps = np.array(common, dtype=float)
    if not steps.size:
        return steps, steps, steps, steps
    values = np.array([[d[s] for s in common] for d in by_step])
    return steps, values.mean(axis=0), values.min(axis=0), values.max(axis=0)


def plot_curves(runs: list[RunSummary], tasks: list[str], out: Path) -> None:
    """One panel per task: mean over seeds with a min-max band; BC's final success as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, max(1, len(tasks)), figsize=(5.5 * max(1, len(tasks)), 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=False):
        for name, group in plotted_groups(runs, task).items():
            if name == "bc":
                ax.axhline(float(np.mean([r.final.success_rate for r in group])), color="gray", linestyle="--",
                           label="BC (final)")
                continue
            steps, mean, low, high = mean_curve(group)
            if not steps.size:
                continue
            (line,) = ax.plot(steps, mean, "-", label=f"{display(name)} (n={len(group)})")
            ax.fill_between(steps, low, high, alpha=0.15, color=line.get_color())
        ax.set_title(TASK_TITLES.get(task, task))
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def diagnostic_keys(runs: list[RunSummary]) -> list[str]:
    """The metrics of the diagnostics figure that some run logged: the fixed ones, then other `diag/` keys."""
    present = {key for r in runs for key in r.metrics}
    extra = sorted(k for k in present if k.startswith("diag/") and k not in DIAGNOSTIC_KEYS)
    return [k for k in (*DIAGNOSTIC_KEYS, *extra) if k in present][:MAX_PANELS]


def mean_metric(runs: list[RunSummary], key: str, points: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Mean over runs of one metric on a common step grid; each grid point averages the runs that reach it."""
    curves = [r.metrics[key] for r in runs if key in r.metrics and r.metrics[key].step]
    if not curves:
        return np.array([]), np.array([])
    start, end = min(c.step[0] for c in curves), max(c.step[-1] for c in curves)
    grid = np.linspace(start, end, points) if end > start else np.array([float(end)])
    values = np.array([np.interp(grid, c.step, c.value, left=np.nan, right=np.nan) for c in curves])
    covered = ~np.isnan(values)
    mean = np.where(covered.any(axis=0), np.nansum(values, axis=0) / np.maximum(covered.sum(axis=0), 1), np.nan)
    return grid, mean


def plot_diagnostics(runs: list[RunSummary], tasks: list[str], out: Path) -> bool:
    """Rows of tasks, columns of diagnostics, one line per RL method (mean over seeds); False if none logged."""
    keys = diagnostic_keys([r for r in runs if r.algorithm != "bc"])
    if not keys or not tasks:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(tasks), len(keys), figsize=(3.6 * len(keys), 2.8 * len(tasks)), squeeze=False)
    for row, task in zip(axes, tasks, strict=True):
        groups = {n: g for n, g in plotted_groups(runs, task).items() if n != "bc"}
        for ax, key in zip(row, keys, strict=True):
            for name, group in groups.items():
                steps, mean = mean_metric(group, key)
                if steps.size:
                    ax.plot(steps, mean, "-", label=display(name), linewidth=1.2)
            ax.set_title(f"{TASK_TITLES.get(task, task)}: {key}", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        row[0].legend(fontsize=6, loc="best")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return True
