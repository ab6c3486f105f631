"""`dexlab bench promote`: a variant's result files become the preset's, once the preset adopts its overrides.

When a preset changes to a variant's values, the variant's runs are exactly what `dexlab bench reproduce`
would now run for the preset; promoting renames them instead of spending the compute again. The preset's
old files (run with the old values) are kept under another variant label, with the overrides that
reproduce them, so both arms of the comparison stay on the results page. So are the preset's files that no
variant file replaces (their seeds are then missing from the preset until rerun). Every other variant file of
the algorithm was run with the old preset's values too: its overrides gain the fields that now differ, so it
stays reproducible under its label (`dexlab bench rebase` does this alone, after an earlier preset change).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from worker.bench.plan import Job, ReproduceOptions, Variant, plan_job, reproduces
from worker.bench.results import (
    RunSummary,
    canonical,
    config_defaults,
    is_stale,
    load_results,
    matches,
    read_result,
    write_result,
)


@dataclass
class Promotion:
    """One variant file to move onto the preset's name, and what happens to the file already there."""

    variant_file: Path | None
    """None for a preset file that no variant file replaces: it only moves to `kept_as`."""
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


@dataclass
class Rebase:
    """A variant file whose overrides must grow to reproduce it under the current preset."""

    file: Path
    overrides: dict[str, Any]
    """The full new overrides: the old ones plus the file's values of the fields the preset changed."""


@dataclass
class Unreproducible:
    """A file that no override set reproduces (another recording or task revision): left as it is."""

    file: Path
    reason: str


def _variant_of(summary: RunSummary, overrides: dict[str, Any] | None = None) -> Variant | None:
    if summary.variant is None:
        return None
    return Variant(summary.variant, summary.algorithm, summary.variant_overrides if overrides is None else overrides)


def _differences(summary: RunSummary, job: Job) -> str:
    """`field=value, ...` of the file's config where it differs from the job's (else: its task revision)."""
    fields = differing(resolved_config(summary), job.config)
    return ", ".join(f"{k}={v!r}" for k, v in fields.items()) or "its task revision"


def _why_not(summary: RunSummary, job: Job) -> str:
    if summary.dataset != job.dataset:
        return f"learned from {summary.dataset!r}, its runs now from {job.dataset!r}"
    return f"differs in {_differences(summary, job)}"


def rebased(summary: RunSummary, root: Path) -> Rebase | Unreproducible | None:
    """What `summary` (a variant file) needs under the current preset: nothing (None), new overrides, or it
    cannot be reproduced at all."""
    job = plain_job(summary, _variant_of(summary))
    if reproduces(summary, job, summary.final_episodes):
        return None
    path = summary.key.path(root)
    if summary.dataset != job.dataset:
        return Unreproducible(path, _why_not(summary, job))
    overrides = {**summary.variant_overrides, **differing(resolved_config(summary), job.config)}
    new_job = plain_job(summary, _variant_of(summary, overrides))
    if not reproduces(summary, new_job, summary.final_episodes):
        return Unreproducible(path, _why_not(summary, new_job))
    return Rebase(path, overrides)


def plan_rebases(root: Path, algorithm: str, tasks: list[str] | None = None,
                 skip_variant: str | None = None) -> tuple[list[Rebase], list[Unreproducible]]:
    """Every variant file of `algorithm` (but `skip_variant`'s) that the current preset no longer reproduces
    under its overrides: the ones new overrides fix, and the ones they cannot."""
    rebases: list[Rebase] = []
    unreproducible: list[Unreproducible] = []
    for summary in load_results(root, tasks):
        if summary.algorithm != algorithm or summary.variant in (None, skip_variant):
            continue
        outcome = rebased(summary, root)
        if isinstance(outcome, Rebase):
            rebases.append(outcome)
        elif isinstance(outcome, Unreproducible):
            unreproducible.append(outcome)
    return rebases, unreproducible


def apply_rebase(rebase: Rebase, root: Path) -> None:
    """Rewrite the file with its new overrides (its results untouched)."""
    write_result(read_result(rebase.file).model_copy(update={"variant_overrides": rebase.overrides}), root)


def _kept(old: RunSummary, root: Path, keep_old_as: str) -> tuple[Path, dict[str, Any]]:
    """Where a preset file run with the old values goes, and the overrides that reproduce it there."""
    job = plain_job(old)
    overrides = differing(resolved_config(old), job.config)
    kept_job = plain_job(old, Variant(keep_old_as, old.algorithm, overrides))
    if not matches(old, kept_job.config, old.final_episodes):
        raise ValueError(f"{job.key.path(root)}: no override set reproduces it under {keep_old_as!r} (differs in "
                         f"{', '.join(differing(resolved_config(old), kept_job.config))})")
    kept = kept_job.key.path(root)
    if kept.exists():
        raise ValueError(f"{kept} exists: choose another --keep-old-as label")
    return kept, overrides


def plan_orphans(root: Path, algorithm: str, keep_old_as: str | None, targets: set[Path],
                 tasks: list[str] | None = None) -> list[Promotion]:
    """The preset's files of `algorithm` run with old values that no promoted file replaces: each is kept
    under `keep_old_as` (a Promotion without a variant file). Raises ValueError when one would be lost."""
    orphans = []
    for old in load_results(root, tasks):
        path = old.key.path(root)
        if old.algorithm != algorithm or old.variant is not None or path in targets:
            continue
        job = plain_job(old)
        if is_stale(old) or old.dataset != job.dataset or matches(old, job.config, old.final_episodes):
            continue  # another task revision's or recording's history, or already the preset's
        if keep_old_as is None:
            raise ValueError(f"{path} was run with other settings: pass --keep-old-as LABEL to keep it")
        kept, overrides = _kept(old, root, keep_old_as)
        orphans.append(Promotion(None, path, kept, keep_old_as, overrides))
    return orphans


def plan_promotions(root: Path, algorithm: str, variant: str, keep_old_as: str | None,
                    tasks: list[str] | None = None) -> list[Promotion]:
    """Check every file of `algorithm-variant` under `root` against the preset's job; raise ValueError
    naming the file and fields where one does not match, or where an old preset file would be lost.
    The preset's other old files come last, as promotions without a variant file (`plan_orphans`)."""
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
            raise ValueError(f"{source}: not what the {summary.preset} preset runs now (differs in "
                             f"{_differences(summary, job)}); change the preset first")
        target = job.key.path(root)
        kept, overrides = None, {}
        if target.exists():
            old = read_result(target)
            if matches(old, job.config, old.final_episodes):
                raise ValueError(f"{target} already matches the preset: nothing to promote {source} over")
            if keep_old_as is None:
                raise ValueError(f"{target} was run with other settings: pass --keep-old-as LABEL to keep it")
            kept, overrides = _kept(old, root, keep_old_as)
        promotions.append(Promotion(source, target, kept, keep_old_as if kept else None, overrides))
    targets = {p.preset_file for p in promotions}
    return promotions + plan_orphans(root, algorithm, keep_old_as, targets, tasks)


def apply_promotion(promotion: Promotion, root: Path) -> None:
    """Write the kept old file, then the promoted one over the preset's name and drop the variant's (an orphan,
    with no variant file, only moves to its kept name)."""
    if promotion.kept_as is not None:
        old = read_result(promotion.preset_file)
        write_result(old.model_copy(update={"variant": promotion.kept_label,
                                            "variant_overrides": promotion.kept_overrides}), root)
    if promotion.variant_file is None:
        promotion.preset_file.unlink()
        return
    summary = read_result(promotion.variant_file)
    write_result(summary.model_copy(update={"variant": None, "variant_overrides": {}}), root)
    promotion.variant_file.unlink()
