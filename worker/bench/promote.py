"""`dexlab bench promote`: a variant's result files become the preset's, once the preset adopts its overrides.

When a preset changes to a variant's values, the variant's runs are exactly what `dexlab bench reproduce`
would now run for the preset; promoting renames them instead of spending the compute again. The preset's
old files (run with the old values) are kept under another variant label, with the overrides that
reproduce them, so both arms of the comparison stay on the results page.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from worker.bench.plan import Job, ReproduceOptions, Variant, plan_job
from worker.bench.results import (
    RunSummary,
    canonical,
    config_defaults,
    load_results,
    matches,
    read_result,
    write_result,
)


@dataclass
class Promotion:
    """One variant file to move onto the preset's name, and what happens to the file already there."""

    variant_file: Path
    preset_file: Path
    kept_as: Path | None
    """Where the preset's old file goes (None: there was none)."""
    kept_label: str | None
    """The variant label the old file is kept under."""
    kept_overrides: dict[str, Any]
    """The overrides that reproduce the old file under its new label."""


def plain_job(summary: RunSummary, variant: Variant | None = None) -> Job:
    """The job `dexlab bench reproduce` plans for `summary`'s task, seed, preset and budget (with `variant`)."""
    opts = ReproduceOptions(tasks=[summary.task], demos=summary.n_demos or 15, budget_steps=summary.budget_steps,
                            bc_updates=summary.budget_steps, budget_scale={}, preset=summary.preset)
    return plan_job(opts, summary.task, summary.algorithm, variant, summary.seed, opts.demos, summary.role)


def resolved_config(summary: RunSummary) -> dict[str, Any]:
    """The file's config with fields added to the code since it was written filled at their defaults."""
    return {**config_defaults(summary.algorithm), **canonical(summary.config)}


def differing(config: dict[str, Any], wanted: dict[str, Any]) -> dict[str, Any]:
    """The entries of `config` whose value differs from `wanted`'s (the keys of `wanted`)."""
    wanted = canonical(wanted)
    return {k: config.get(k) for k in wanted if config.get(k) != wanted[k]}


def plan_promotions(root: Path, algorithm: str, variant: str, keep_old_as: str | None,
                    tasks: list[str] | None = None) -> list[Promotion]:
    """Check every file of `algorithm-variant` under `root` against the preset's job; raise ValueError
    naming the file and fields where one does not match, or where an old preset file would be lost."""
    found = [s for s in load_results(root, tasks) if s.algorithm == algorithm and s.variant == variant]
    if not found:
        raise ValueError(f"no result files of {algorithm}-{variant} under {root}/")
    promotions = []
    for summary in found:
        job = plain_job(summary)
        source = summary.key.path(root)
        if summary.dataset != job.dataset:
            raise ValueError(f"{source}: learned from {summary.dataset!r}, the preset's runs from {job.dataset!r}")
        if not matches(summary, job.config, summary.final_episodes):
            fields = differing(resolved_config(summary), job.config)
            raise ValueError(f"{source}: not what the {summary.preset} preset runs now (differs in "
                             f"{', '.join(f'{k}={v!r}' for k, v in fields.items()) or 'its task revision'}); "
                             "change the preset first")
        target = job.key.path(root)
        kept, overrides = None, {}
        if target.exists():
            old = read_result(target)
            if matches(old, job.config, old.final_episodes):
                raise ValueError(f"{target} already matches the preset: nothing to promote {source} over")
            if keep_old_as is None:
                raise ValueError(f"{target} was run with other settings: pass --keep-old-as LABEL to keep it")
            overrides = differing(resolved_config(old), job.config)
            kept_job = plain_job(old, Variant(keep_old_as, algorithm, overrides))
            if not matches(old, kept_job.config, old.final_episodes):
                raise ValueError(f"{target}: no override set reproduces it under {keep_old_as!r} (differs in "
                                 f"{', '.join(differing(resolved_config(old), kept_job.config))})")
            kept = kept_job.key.path(root)
            if kept.exists():
                raise ValueError(f"{kept} exists: choose another --keep-old-as label")
        promotions.append(Promotion(source, target, kept, keep_old_as if kept else None, overrides))
    return promotions


def apply_promotion(promotion: Promotion, root: Path) -> None:
    """Write the kept old file, then the promoted one over the preset's name, then drop the variant's."""
    if promotion.kept_as is not None:
        old = read_result(promotion.preset_file)
        write_result(old.model_copy(update={"variant": promotion.kept_label,
                                            "variant_overrides": promotion.kept_overrides}), root)
    summary = read_result(promotion.variant_file)
    write_result(summary.model_copy(update={"variant": None, "variant_overrides": {}}), root)
    promotion.variant_file.unlink()
