"""The results page from result files alone: statistics, Tables III and IV, the ablation, curves, kept text."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tests.bench.factories import make_summary
from worker.bench.curves import mean_curve, plot_curves
from worker.bench.report import (
    DISCUSSION_MARK,
    ablation_table,
    iqm_table,
    paired_ablation_table,
    render,
    table_iii,
    table_iv,
)
from worker.bench.results import RunSummary, task_revision, write_result
from worker.bench.stats import bootstrap_ci, iqm, stratified_bootstrap_ci


def _runs() -> list:
    runs = [make_summary("cl-sac", s, 0.9, converged=True) for s in (42, 97)]
    runs += [make_summary("cl-sac", 215, 0.2, curve=(0.5, 0.1, 0.2))]
    runs += [make_summary("bc", s, 0.3, curve=(0.3,)) for s in (42, 97, 215)]
    runs += [make_summary("bc", 42, 0.1, n_demos=5, role="ablation", curve=(0.1,))]
    runs += [make_summary("sac", s, 0.0, n_demos=None, budget=1_500, curve=(0.0,)) for s in (42, 97)]
    return runs


def test_iqm_drops_the_outer_quartiles() -> None:
    assert iqm(np.array([0.0, 0.5, 0.6, 1.0])) == 0.55
    assert iqm(np.array([0.2, 0.4, 0.9])) == np.mean([0.2, 0.4, 0.9])


def test_bootstrap_interval_contains_the_estimate() -> None:
    values = np.array([0.7, 0.8, 0.9, 0.85, 0.75])
    low, high = bootstrap_ci(values)
    assert low <= iqm(values) <= high and low >= 0.7 and high <= 0.9


def test_stratified_bootstrap_keeps_each_task_in_every_resample() -> None:
    easy, hard = [1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]
    assert stratified_bootstrap_ci([easy, hard]) == (0.5, 0.5)  # pooled resampling would spread 0..1
    low, high = bootstrap_ci(np.array(easy + hard))
    assert low < 0.5 < high


def test_table_iv_shows_ours_beside_the_paper_with_censoring_budget_and_pooled_successes() -> None:
    table = table_iv(_runs(), "bottle")
    assert table.splitlines()[0] == "| metric | BC | SAC | Ours (CL-SAC) |"
    assert "66.7% ± 33.0%<br>paper 95.7% ± 2.8%" in table
    assert "(1/3 censored)" in table
    assert "| Budget per run | 300 updates | 1,500 steps | 300 steps |" in table
    assert "100/150 (59–74%)" in table  # 45 + 45 + 10 of 150 episodes, Wilson interval
    assert "| Lowest evaluation during training ± std | 30.0% ± 0.0% | 0.0% ± 0.0% | 36.7% ± 18.9% |" in table
    assert "| Seeds | 42, 97, 215 | 42, 97 | 42, 97, 215 |" in table


def test_table_iii_groups_bc_by_demo_count() -> None:
    table = table_iii(_runs(), "bottle")
    assert table is not None and table.splitlines()[0] == "| metric | 5 traj. | 15 traj. |"
    assert "10.0% ± 0.0%<br>paper 8.2%" in table
    assert "| Seeds | 1 | 3 |" in table
    assert table_iii(_runs(), "drill") is None


def test_ablation_table_appears_only_with_a_variant() -> None:
    runs = _runs() + [make_summary("bc-sac", s, 0.5) for s in (42, 97)]
    assert ablation_table(runs, "bottle") is None
    runs += [make_summary("cl-sac", s, 0.6, variant="nocl", variant_overrides={"cl_weight": 0}) for s in (42, 97)]
    table = ablation_table(runs, "bottle")
    assert table is not None
    rows = table.splitlines()[2:]
    assert [row.split(" | ")[0] for row in rows] == ["| BC+SAC", "| Ours (CL-SAC)", "| cl-sac-nocl"]
    assert '`{"cl_weight": 0}`' in rows[2] and "60.0% ± 0.0%" in rows[2]
    assert "cl-sac-nocl" not in table_iv(runs, "bottle")  # variants stay out of Table IV


def test_paired_ablation_pairs_only_seeds_that_share_a_recording() -> None:
    def on(summary: RunSummary, digest: str) -> RunSummary:
        return summary.model_copy(update={"dataset_digest": digest})

    runs = [on(make_summary("cl-sac", 42, 0.8), "a"), on(make_summary("cl-sac", 97, 1.0), "a"),
            on(make_summary("bc-sac", 42, 0.9, variant="critic2", variant_overrides={"updates_per_step": 2}), "a"),
            on(make_summary("bc-sac", 97, 0.5, variant="critic2", variant_overrides={"updates_per_step": 2}), "b"),
            make_summary("bc-sac", 42, 0.1)]
    table = paired_ablation_table(runs)
    assert table is not None
    [row] = table.splitlines()[2:]
    assert row.startswith("| bottle | bc-sac-critic2 | 1 | 42: 80 vs 90 | 80.0% | 90.0% | -10.0 points | 0 / 0 / 1 |")
    assert paired_ablation_table(runs[:2] + runs[3:]) is None
    assert "### Paired on one recording" in render(runs, root=Path("r"), figure="f.png")


def test_iqm_table_covers_every_task_and_the_stratified_total() -> None:
    runs = _runs() + [make_summary("cl-sac", s, 0.5, task="drill") for s in (42, 97)]
    table = iqm_table(runs, ["bottle", "drill"])
    row = next(r for r in table.splitlines() if r.startswith("| Ours (CL-SAC)"))
    assert row.startswith("| Ours (CL-SAC) | 5 | ")
    assert "50.0% [50.0, 50.0]" in row  # drill column: both seeds at 50%


def test_render_keeps_the_discussion_and_describes_the_setup_from_the_files() -> None:
    previous = "old tables\n" + DISCUSSION_MARK + "\nOur notes stay.\n"
    page = render(_runs(), root=Path("benchmarks/results"), figure="curves.png", previous=previous)
    assert page.rstrip().endswith("Our notes stay.") and "old tables" not in page
    assert "- Source: 9 result files under `benchmarks/results/` (bottle: 9)" in page
    assert "Budget per run: BC 300 updates; SAC 1,500 steps; Ours (CL-SAC) 300 steps." in page
    assert "## Table IV: bottle grasping" in page and "## Table III" in page
    assert "## Contrastive ablation" not in page


def test_curves_average_seeds_on_common_steps_and_plot(tmp_path: Path) -> None:
    runs = [make_summary(seed=1, curve=(0.2, 0.4)), make_summary(seed=2, curve=(0.4, 0.8, 1.0))]
    steps, mean, low, high = mean_curve(runs)
    assert steps.tolist() == [100, 200] and mean.tolist() == pytest.approx([0.3, 0.6])
    assert low.tolist() == [0.2, 0.4] and high.tolist() == [0.4, 0.8]
    plot_curves(_runs(), ["bottle"], tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 1000


def test_report_command_rebuilds_the_page_from_files_without_a_database(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    from backend.cli.main import app
    from backend.config import get_settings

    monkeypatch.setenv("DEXLAB_DATABASE_URL", "postgresql+psycopg://nobody:x@127.0.0.1:9/none")
    get_settings.cache_clear()
    for run in _runs():
        write_result(run, tmp_path / "results")
    out = tmp_path / "docs" / "results.md"
    out.parent.mkdir()
    out.write_text("stale\n" + DISCUSSION_MARK + "\nKept.\n")
    result = CliRunner().invoke(app, ["bench", "report", "--results", str(tmp_path / "results"), "--out", str(out)])
    get_settings.cache_clear()
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert "| metric | BC | SAC | Ours (CL-SAC) |" in page and page.rstrip().endswith("Kept.")
    assert (out.parent / "results_curves.png").exists() and (out.parent / "results_diagnostics.png").exists()
    assert "![training diagnostics](results_diagnostics.png)" in page
    empty = CliRunner().invoke(app, ["bench", "report", "--results", str(tmp_path / "none"), "--out", str(out)])
    assert empty.exit_code == 1 and "no result files" in empty.output


def test_diagnostics_figure_lists_logged_keys_and_averages_the_runs_that_reach_a_step(tmp_path: Path) -> None:
    from worker.bench.curves import diagnostic_keys, mean_metric, plot_diagnostics
    from worker.bench.results import Curve

    short = make_summary(seed=1).model_copy(update={"metrics": {
        "diag/demo_mse": Curve(step=[0, 100], value=[0.0, 1.0]), "diag/zeta": Curve(step=[0], value=[1.0])}})
    long = make_summary(seed=2).model_copy(update={"metrics": {
        "diag/demo_mse": Curve(step=[0, 200], value=[2.0, 4.0]), "losses/alpha": Curve(step=[0], value=[1.0])}})
    assert diagnostic_keys([short, long]) == ["diag/demo_mse", "losses/alpha", "diag/zeta"]
    steps, mean = mean_metric([short, long], "diag/demo_mse", points=3)
    assert steps.tolist() == [0, 100, 200] and mean.tolist() == pytest.approx([1.0, 2.0, 4.0])
    assert plot_diagnostics([short, long], ["bottle"], tmp_path / "d.png") and (tmp_path / "d.png").stat().st_size
    assert not plot_diagnostics([make_summary("bc").model_copy(update={"metrics": {}})], ["bottle"], tmp_path / "e.png")


def test_setup_flags_seeds_that_ran_with_different_configs() -> None:
    from worker.bench.report import mixed_configs

    runs = _runs()
    assert mixed_configs(runs) == []
    odd = runs[0].model_copy(update={"config": {**runs[0].config, "actor_lr": 1e-4}})
    assert mixed_configs([odd, *runs[1:]]) == ["bottle cl-sac (actor_lr)"]
    assert "**Seeds ran with different configs**: bottle cl-sac (actor_lr)." in render(
        [odd, *runs[1:]], root=Path("r"), figure="c.png")


def test_drop_below_start_compares_evaluations_around_the_actor_start() -> None:
    from worker.bench.report import actor_start_step, drop_below_start
    from worker.bench.results import EvalPoint

    run = make_summary("cl-sac")
    assert actor_start_step(run) == 3_000  # learning_starts 1,000 + 2,000 critic-only updates
    points = [EvalPoint(step=s, wall_s=1.0, success_rate=v, mean_reward=0.0)
              for s, v in ((2_000, 0.6), (4_000, 0.35), (6_000, 0.9))]
    assert drop_below_start(run.model_copy(update={"evaluations": points})) == pytest.approx(0.25)
    assert drop_below_start(run.model_copy(update={"evaluations": points[:1]})) is None  # nothing after
    assert drop_below_start(make_summary("sac")) is None  # not BC-initialised
    assert "| Worst drop below the BC start once the actor moves | N/A | N/A | N/A |" in table_iv(_runs(), "bottle")


def test_every_run_table_lists_each_seed_with_its_curve_and_final_interval() -> None:
    from worker.bench.report import runs_table

    table = runs_table(_runs())
    rows = [line for line in table.splitlines()[2:] if "| Ours (CL-SAC) |" in line]
    assert len(rows) == 3 and rows[0].startswith("| bottle | Ours (CL-SAC) | 42 |")
    assert all("% (" in row and "–)" not in row for row in rows)  # a Wilson interval per run


def test_runs_from_an_older_task_revision_are_marked_where_they_count() -> None:
    runs = _runs()
    assert "†" not in render(runs, root=Path("r"), figure="c.png")
    old = runs[0].model_copy(update={"task_revision": 1})  # cl-sac seed 42
    page = render([old, *runs[1:]], root=Path("r"), figure="c.png")
    assert "| metric | BC | SAC | Ours (CL-SAC)† |" in page
    stale = f"1 files are from an older revision of their task** (bottle: revision [1] of {task_revision('bottle')}"
    assert stale in page
    assert "| bottle | Ours (CL-SAC)† | 42 |" in page and "| bottle | Ours (CL-SAC) | 97 |" in page


def test_runs_from_demos_recorded_another_way_are_marked_and_counted() -> None:
    runs = _runs()
    other = runs[3].model_copy(update={"dataset": "repro-bottle"})  # bc seed 42, consecutive-seed demos
    page = render([*runs[:3], other, *runs[4:]], root=Path("r"), figure="c.png")
    assert "| metric | BC† | SAC | Ours (CL-SAC) |" in page
    assert "1 files learned from demonstrations recorded another way** (datasets `repro-bottle`" in page


def test_setup_tells_which_files_share_a_recording() -> None:
    from worker.bench.report import recordings_lines

    runs = _runs()
    assert recordings_lines(runs) == []  # no file names a digest: nothing to say
    first, second = "a" * 16, "b" * 16
    tagged = [r.model_copy(update={"dataset_digest": first if i < 2 else second}) for i, r in enumerate(runs[:3])]
    line = recordings_lines([*tagged, *runs[3:]])[0]
    dataset = runs[0].dataset
    assert f"`{dataset}`: `aaaaaaaa` 2 files, `bbbbbbbb` 1 files" in line
    assert "; 4 older files name none." in line  # the BC files; SAC from scratch learns from no demonstrations


def test_every_run_table_shows_dropped_grasps_where_the_file_recorded_them() -> None:
    from worker.bench.report import runs_table

    old, new = make_summary("cl-sac", 42, 0.8), make_summary("cl-sac", 97, 0.8)
    new.final.dropped_rate = 0.12
    rows = runs_table([old, new]).splitlines()
    assert "| dropped |" in rows[0]
    assert "| 10% | – |" in rows[2] and "| 10% | 12% |" in rows[3]  # collisions, then dropped


def test_figures_draw_each_methods_preset_runs_not_named_variants() -> None:
    from worker.bench.curves import plotted_groups

    runs = [make_summary("cl-sac", seed=1), make_summary("cl-sac", seed=2),
            make_summary("cl-sac", seed=1, variant="cl01", variant_overrides={"cl_weight": 0.1}),
            make_summary("sac", seed=1)]
    groups = plotted_groups(runs, "bottle")
    assert sorted(groups) == ["cl-sac", "sac"]
    assert [r.seed for r in groups["cl-sac"]] == [1, 2] and all(r.variant is None for r in groups["cl-sac"])
