"""Reproduction report: statistics, tables beside the paper's numbers, censoring, and kept discussion."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from worker.bench.report import DISCUSSION_MARK, RunRecord, plot_curves, render
from worker.bench.stats import bootstrap_ci, iqm


def _record(algo: str, seed: int, success: float, converged: bool = True, n_demos: int = 15) -> RunRecord:
    curve = [{"step": s, "wall_s": s / 100, "success_rate": min(1.0, success * s / 300), "mean_reward": s}
             for s in (100, 200, 300)]
    return RunRecord(task="bottle", algorithm=algo, seed=seed, n_demos=n_demos, run_id=seed, status="succeeded",
                     success_rate=success, mean_reward=1000 * success, std_reward=10.0, n_episodes=20,
                     converged=converged, convergence_step=200 if converged else None,
                     convergence_wall_s=120.0 if converged else None, convergence_evals=2 if converged else None,
                     wall_s=300.0, eval_every=100, curve=curve, in_comparison=algo != "bc" or n_demos == 15)


def test_iqm_drops_the_outer_quartiles() -> None:
    assert iqm(np.array([0.0, 0.5, 0.6, 1.0])) == 0.55
    assert iqm(np.array([0.2, 0.4, 0.9])) == np.mean([0.2, 0.4, 0.9])


def test_bootstrap_interval_contains_the_estimate() -> None:
    values = np.array([0.7, 0.8, 0.9, 0.85, 0.75])
    low, high = bootstrap_ci(values)
    assert low <= iqm(values) <= high and low >= 0.7 and high <= 0.9


def test_render_shows_ours_beside_paper_and_counts_censored_runs(tmp_path: Path) -> None:
    records = [_record("cl-sac", s, 0.9) for s in (42, 97)] + [_record("cl-sac", 215, 0.2, converged=False)]
    records += [_record("bc", s, 0.3) for s in (42, 97, 215)] + [_record("bc", 42, 0.1, n_demos=5)]
    previous = "old\n" + DISCUSSION_MARK + "\nOur notes stay.\n"
    page = render(records, tasks=["bottle"], algorithms=["bc", "cl-sac"], demo_counts=[5, 15],
                  setup="- setup", figure="curves.png", previous=previous)
    assert "66.7% ± 33.0%" in page and "paper 95.7% ± 2.8%" in page
    assert "(1/3 censored)" in page
    assert "10.0% ± 0.0%<br>paper 8.2%" in page  # Table III, 5 demos
    assert page.rstrip().endswith("Our notes stay.")
    plot_curves(records, ["bottle"], ["bc", "cl-sac"], tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 1000


def test_setup_section_is_kept_when_tables_are_regenerated() -> None:
    from worker.bench.report import setup_section

    page = render([_record("sac", 1, 0.5)], tasks=["bottle"], algorithms=["sac"], demo_counts=[],
                  setup="- Command: `dexlab bench reproduce ...`\n- Budget: 10,000 steps", figure="c.png")
    assert setup_section(page) == "- Command: `dexlab bench reproduce ...`\n- Budget: 10,000 steps"
    assert "Best evaluation during training" in page
