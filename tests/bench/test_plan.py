"""The reproduction's plan: jobs, per-algorithm budgets, variants, and skipping runs already on file."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.bench.factories import make_summary
from worker.bench.plan import ReproduceOptions, parse_scale, parse_variant, pending, plan_jobs
from worker.bench.results import task_revision, write_result


def _opts(**kw) -> ReproduceOptions:  # noqa: ANN003
    base = {"tasks": ["bottle"], "algorithms": ["bc", "sac", "cl-sac"], "seeds": [42, 97], "ablation": [5, 15],
            "budget_steps": 1_000, "budget_scale": {"sac": 5.0}, "bc_updates": 200}
    return ReproduceOptions(**{**base, **kw})


def _written(job, tmp_path: Path, episodes: int = 50) -> Path:  # noqa: ANN001
    summary = make_summary(job.key.algorithm, job.key.seed, n_demos=job.key.n_demos, role=job.key.role,
                           variant=job.key.variant, episodes=episodes)
    return write_result(summary.model_copy(update={"config": job.config, "final_episodes": episodes}), tmp_path)


def test_plan_has_comparison_variants_and_the_bc_ablation_with_scaled_budgets() -> None:
    jobs = plan_jobs(_opts(variants=[parse_variant('nocl=cl-sac:{"cl_weight": 0}')]))
    names = [j.key.path(Path("r")).name for j in jobs]
    assert names == ["bc-42.json", "bc-97.json", "sac-42.json", "sac-97.json", "cl-sac-42.json", "cl-sac-97.json",
                     "cl-sac-nocl-42.json", "cl-sac-nocl-97.json", "bc-5demos-42.json", "bc-5demos-97.json"]
    by_name = dict(zip(names, jobs, strict=True))
    assert by_name["sac-42.json"].config["total_env_steps"] == 5_000
    assert by_name["cl-sac-42.json"].config["total_env_steps"] == 1_000
    assert by_name["bc-42.json"].config["bc_updates"] == 200
    assert by_name["cl-sac-nocl-42.json"].config["cl_weight"] == 0
    assert by_name["cl-sac-42.json"].config["cl_weight"] != 0
    assert by_name["bc-5demos-42.json"].config["max_demos"] == 5
    assert by_name["bc-5demos-42.json"].key.role == "ablation"
    assert "max_demos" not in by_name["sac-42.json"].config


def test_overrides_apply_all_then_algorithm_then_variant() -> None:
    opts = _opts(algorithms=["cl-sac"], ablation=[], seeds=[1],
                 overrides={"all": {"eval_every": 100, "gamma": 0.9}, "cl-sac": {"gamma": 0.95}},
                 variants=[parse_variant('t=cl-sac:{"gamma": 0.97}')])
    base, variant = plan_jobs(opts)
    assert (base.config["eval_every"], base.config["gamma"]) == (100, 0.95)
    assert (variant.config["eval_every"], variant.config["gamma"]) == (100, 0.97)


@pytest.mark.parametrize("text", ["nocl", "nocl=xyz", "sac=bc", "x y=cl-sac", 'v=cl-sac:[1]'])
def test_malformed_variants_are_refused(text: str) -> None:
    with pytest.raises(ValueError, match="variant"):
        parse_variant(text)


def test_budget_scale_parses_and_refuses_nonsense() -> None:
    assert parse_scale("sac=5, ppo=2.5") == {"sac": 5.0, "ppo": 2.5}
    assert parse_scale("") == {}
    for bad in ("sac", "dqn=2", "sac=0"):
        with pytest.raises(ValueError, match="budget scale"):
            parse_scale(bad)


def test_runs_on_file_are_skipped_and_stale_or_forced_ones_rerun(tmp_path: Path) -> None:
    jobs = plan_jobs(_opts())
    done = _written(jobs[0], tmp_path)
    todo, skipped = pending(jobs, tmp_path, 50)
    assert skipped == [jobs[0]] and todo == jobs[1:]
    assert pending(jobs, tmp_path, 20)[1] == []  # another final-evaluation size does not match
    assert pending(plan_jobs(_opts(bc_updates=300)), tmp_path, 50)[1] == []  # another budget does not match
    assert pending(jobs, tmp_path, 50, force=True) == (jobs, [])
    assert done.exists()


def test_dry_run_lists_what_runs_and_what_is_skipped(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from backend.cli.main import app

    opts = ReproduceOptions(algorithms=["sac"], seeds=[1, 2], ablation=[], budget_steps=300, budget_scale={})
    _written(plan_jobs(opts)[0], tmp_path)
    args = ["bench", "reproduce", "--dry-run", "--algorithms", "sac", "--seeds", "1,2", "--ablation", "",
            "--budget-steps", "300", "--budget-scale", "", "--results", str(tmp_path)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert f"skip {tmp_path}/bottle/sac-1.json" in result.output
    assert f"run  {tmp_path}/bottle/sac-2.json  (300 steps)" in result.output
    bad = CliRunner().invoke(app, [*args, "--variant", "oops"])
    assert bad.exit_code == 2 and "variant 'oops'" in bad.output


def test_demos_recorded_another_way_make_their_files_and_runs_distinct(tmp_path: Path) -> None:
    spread, consecutive = plan_jobs(_opts(algorithms=["cl-sac"], seeds=[42])), plan_jobs(
        _opts(algorithms=["cl-sac"], seeds=[42], spread=False))
    rev = task_revision("bottle")
    assert (spread[0].dataset, consecutive[0].dataset) == (f"repro-spread-bottle-r{rev}", f"repro-bottle-r{rev}")
    assert spread[0].run_name == f"repro-spread-bottle-r{rev}-cl-sac-s42-d15"
    assert consecutive[0].run_name == f"repro-bottle-r{rev}-cl-sac-s42-d15"
    _written(consecutive[0], tmp_path)
    summary_path = consecutive[0].key.path(tmp_path)
    text = summary_path.read_text().replace(f'"repro-spread-bottle-r{rev}"', f'"repro-bottle-r{rev}"')
    summary_path.write_text(text)
    assert pending(consecutive, tmp_path, 50)[1] == consecutive
    assert pending(spread, tmp_path, 50)[1] == []  # same file, other demos: redone


def test_demos_recorded_on_an_older_revision_are_not_reused(tmp_path: Path) -> None:
    """A recording stores the rewards of its revision: a file from an older one's dataset is redone."""
    job = plan_jobs(_opts(algorithms=["cl-sac"], seeds=[42]))[0]
    rev = task_revision("bottle")
    _written(job, tmp_path)
    assert pending([job], tmp_path, 50)[1] == [job]
    summary_path = job.key.path(tmp_path)
    summary_path.write_text(summary_path.read_text().replace(f'"repro-spread-bottle-r{rev}"',
                                                             f'"repro-spread-bottle-r{rev - 1}"'))
    assert pending([job], tmp_path, 50)[1] == []


def test_a_variant_may_set_its_own_budget() -> None:
    base, longer = plan_jobs(_opts(algorithms=["cl-sac"], seeds=[42], ablation=[],
                                   variants=[parse_variant('b2k=cl-sac:{"total_env_steps": 2000}')]))
    assert (base.budget_steps, base.config["total_env_steps"]) == (1_000, 1_000)
    assert (longer.budget_steps, longer.config["total_env_steps"]) == (2_000, 2_000)
    assert longer.variant_overrides == {"total_env_steps": 2000}
