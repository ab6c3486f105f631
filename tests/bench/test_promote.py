"""`dexlab bench promote`: a variant's files take the preset's name only when they are what the preset runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from backend.cli.main import app
from backend.runs_service import build_train_config
from tests.bench.factories import make_summary
from worker.bench.plan import Variant
from worker.bench.promote import apply_promotion, apply_rebase, plain_job, plan_promotions, plan_rebases
from worker.bench.results import matches, read_result, write_result

PRESET_CL_WEIGHT = build_train_config(algorithm="cl-sac", task="bottle")["cl_weight"]


def _old_preset_file(tmp_path: Path) -> Path:
    """The preset's file as an older preset ran it (another actor learning rate)."""
    summary = make_summary(success=0.4)
    return write_result(summary.model_copy(update={"config": {**summary.config, "actor_lr": 1e-4}}), tmp_path)


def _variant_file(tmp_path: Path, overrides: dict) -> Path:  # type: ignore[type-arg]
    return write_result(make_summary(success=0.9, variant="new", variant_overrides=overrides), tmp_path)


def test_a_variant_at_the_preset_values_replaces_the_preset_file_and_the_old_one_is_kept(tmp_path: Path) -> None:
    old = _old_preset_file(tmp_path)
    source = _variant_file(tmp_path, {"cl_weight": PRESET_CL_WEIGHT})
    [promotion] = plan_promotions(tmp_path, "cl-sac", "new", "old")
    assert promotion.kept_overrides == {"actor_lr": 1e-4}
    apply_promotion(promotion, tmp_path)

    promoted = read_result(old)
    assert (promoted.variant, promoted.variant_overrides, promoted.final.success_rate) == (None, {}, 0.9)
    assert matches(promoted, plain_job(promoted).config, 50)
    kept = read_result(tmp_path / "bottle" / "cl-sac-old-42.json")
    assert (kept.variant, kept.variant_overrides, kept.final.success_rate) == ("old", {"actor_lr": 1e-4}, 0.4)
    assert matches(kept, plain_job(kept, Variant("old", "cl-sac", {"actor_lr": 1e-4})).config, 50)
    assert not source.exists()


def test_a_variant_off_the_preset_is_refused_naming_the_field(tmp_path: Path) -> None:
    _variant_file(tmp_path, {"cl_weight": 0.0})
    with pytest.raises(ValueError, match=r"cl-sac-new-42.json: not what the fast preset runs now .*cl_weight=0.0"):
        plan_promotions(tmp_path, "cl-sac", "new", "old")


def test_an_old_preset_file_is_never_overwritten_without_a_label_for_it(tmp_path: Path) -> None:
    _old_preset_file(tmp_path)
    _variant_file(tmp_path, {"cl_weight": PRESET_CL_WEIGHT})
    with pytest.raises(ValueError, match="pass --keep-old-as"):
        plan_promotions(tmp_path, "cl-sac", "new", None)


def test_cli_dry_run_changes_nothing_and_a_refusal_exits_2(tmp_path: Path) -> None:
    old = _old_preset_file(tmp_path)
    source = _variant_file(tmp_path, {"cl_weight": PRESET_CL_WEIGHT})
    before = old.read_text()
    args = ["bench", "promote", "new", "--algorithm", "cl-sac", "--results", str(tmp_path)]
    dry = CliRunner().invoke(app, [*args, "--keep-old-as", "old", "--dry-run"])
    assert dry.exit_code == 0, dry.output
    assert f"would promote {source} -> {old}" in dry.output
    assert old.read_text() == before and source.exists()
    refused = CliRunner().invoke(app, args)
    assert refused.exit_code == 2 and "--keep-old-as" in refused.output
    assert CliRunner().invoke(app, [*args, "--keep-old-as", "old"]).exit_code == 0
    assert not source.exists() and read_result(old).final.success_rate == 0.9


def _old_variant_file(tmp_path: Path, label: str = "nocl", dataset: str | None = None) -> Path:
    """A variant file run under the older preset (another actor learning rate) with its overrides then."""
    summary = make_summary(success=0.7, variant=label, variant_overrides={"cl_weight": 0.0})
    update = {"config": {**summary.config, "actor_lr": 1e-4}, **({"dataset": dataset} if dataset else {})}
    return write_result(summary.model_copy(update=update), tmp_path)


def test_promoting_keeps_a_preset_file_no_variant_file_replaces(tmp_path: Path) -> None:
    orphan = make_summary(seed=97, success=0.3)
    orphan_file = write_result(orphan.model_copy(update={"config": {**orphan.config, "actor_lr": 1e-4}}), tmp_path)
    _variant_file(tmp_path, {"cl_weight": PRESET_CL_WEIGHT})
    with pytest.raises(ValueError, match=r"cl-sac-97.json was run with other settings"):
        plan_promotions(tmp_path, "cl-sac", "new", None)
    promotions = plan_promotions(tmp_path, "cl-sac", "new", "old")
    assert [p.variant_file is None for p in promotions] == [False, True]
    for promotion in promotions:
        apply_promotion(promotion, tmp_path)
    assert not orphan_file.exists()
    kept = read_result(tmp_path / "bottle" / "cl-sac-old-97.json")
    assert (kept.variant_overrides, kept.final.success_rate) == ({"actor_lr": 1e-4}, 0.3)
    assert matches(kept, plain_job(kept, Variant("old", "cl-sac", {"actor_lr": 1e-4})).config, 50)


def test_rebase_adds_the_changed_preset_fields_to_a_variants_overrides(tmp_path: Path) -> None:
    source = _old_variant_file(tmp_path)
    before = read_result(source)
    assert not matches(before, plain_job(before, Variant("nocl", "cl-sac", {"cl_weight": 0.0})).config, 50)
    [rebase], left = plan_rebases(tmp_path, "cl-sac")
    assert left == [] and rebase.overrides == {"cl_weight": 0.0, "actor_lr": 1e-4}
    apply_rebase(rebase, tmp_path)
    after = read_result(source)
    assert after.final == before.final and after.config == before.config
    assert matches(after, plain_job(after, Variant("nocl", "cl-sac", rebase.overrides)).config, 50)
    assert plan_rebases(tmp_path, "cl-sac") == ([], [])


def test_rebase_leaves_a_file_of_another_recording_and_says_why(tmp_path: Path) -> None:
    source = _old_variant_file(tmp_path, dataset="repro-bottle")
    before = source.read_text()
    rebases, [left] = plan_rebases(tmp_path, "cl-sac")
    assert rebases == [] and left.file == source and "learned from 'repro-bottle'" in left.reason
    result = CliRunner().invoke(app, ["bench", "rebase", "--algorithm", "cl-sac", "--results", str(tmp_path)])
    assert result.exit_code == 0 and f"left {source} as it is" in result.output
    assert source.read_text() == before


def test_cli_rebase_dry_run_changes_nothing_and_promote_rebases_the_other_variants(tmp_path: Path) -> None:
    other = _old_variant_file(tmp_path)
    before = other.read_text()
    args = ["--algorithm", "cl-sac", "--results", str(tmp_path)]
    dry = CliRunner().invoke(app, ["bench", "rebase", *args, "--dry-run"])
    assert dry.exit_code == 0 and f"would rebase {other}" in dry.output and other.read_text() == before
    _old_preset_file(tmp_path)
    _variant_file(tmp_path, {"cl_weight": PRESET_CL_WEIGHT})
    result = CliRunner().invoke(app, ["bench", "promote", "new", "--keep-old-as", "old", *args])
    assert result.exit_code == 0, result.output
    assert f"rebased {other}" in result.output
    assert read_result(other).variant_overrides == {"cl_weight": 0.0, "actor_lr": 1e-4}
