"""Fig. 6-style learning curves from result files: evaluation success over environment steps per task."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from worker.bench.report import comparison, display
from worker.bench.results import RunSummary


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
        for name, group in comparison(runs, task, variants=True).items():
            if name == "bc":
                ax.axhline(float(np.mean([r.final.success_rate for r in group])), color="gray", linestyle="--",
                           label="BC (final)")
                continue
            steps, mean, low, high = mean_curve(group)
            if not steps.size:
                continue
            style = "--" if group[0].variant else "-"
            (line,) = ax.plot(steps, mean, style, label=f"{display(name)} (n={len(group)})")
            ax.fill_between(steps, low, high, alpha=0.15, color=line.get_color())
        ax.set_title(f"{task} grasping")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
