"""What `dexlab bench reproduce` runs: one job per result file, each with its full resolved config."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from backend.runs_service import DEMO_ALGORITHMS, budget_field, build_train_config
from worker.bench.results import ResultKey, RunSummary, matches, read_result, task_revision
from worker.learn.config import ALGORITHMS


@dataclass
class Variant:
    """A named variant of an algorithm: `--variant nocl=cl-sac:'{"cl_weight": 0}'`."""

    label: str
    algorithm: str
    overrides: dict[str, Any]


@dataclass
class ReproduceOptions:
    """What to run; defaults follow issue 13's reproduction (five seeds, 50-episode final evaluations)."""

    tasks: list[str] = field(default_factory=lambda: ["bottle"])
    algorithms: list[str] = field(default_factory=lambda: ["bc", "ppo", "sac", "bc-sac", "awac", "cl-sac"])
    seeds: list[int] = field(default_factory=lambda: [42, 97, 215, 0, 1])
    demos: int = 15
    ablation: list[int] = field(default_factory=lambda: [5, 10, 15, 30, 50])
    budget_steps: int = 15_000
    budget_scale: dict[str, float] = field(default_factory=lambda: {"sac": 5.0, "ppo": 5.0})
    """Per-algorithm multiplier of budget_steps (BC: of bc_updates); SAC and PPO from scratch are the slow ones."""
    bc_updates: int = 3_000
    preset: str = "fast"
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    """{"all": {...}, "<algorithm or algorithm-variant>": {...}} config overrides."""
    variants: list[Variant] = field(default_factory=list)
    final_episodes: int = 50
    """Episodes of the final evaluation (its own job on the policy the run exported)."""
    dataset_prefix: str = "repro"
    spread: bool = True
    """Record the demonstrations at placements stratified over the task's region (`sim-headset --spread`),
    into `<prefix>-spread-<task>`; False records consecutive reset seeds into `<prefix>-<task>`."""
    headset_rate: float = 60.0
    """Frame rate of the simulated headset that records the demonstrations."""


@dataclass
class Job:
    """One run to produce: its result key, full config and budget."""

    key: ResultKey
    config: dict[str, Any]
    budget_steps: int
    overrides: dict[str, Any]
    variant_overrides: dict[str, Any]
    dataset: str | None

    @property
    def run_name(self) -> str:
        """The training run's name in the database (adopted by a later reproduce of the same job)."""
        k = self.key
        return f"{self.dataset or f'repro-{k.task}'}-{k.label}-s{k.seed}-d{k.n_demos or 0}"


def parse_variant(text: str) -> Variant:
    """`label=algorithm:{json overrides}` (the JSON may be omitted)."""
    label, sep, rest = text.partition("=")
    algorithm, _, raw = rest.partition(":")
    if not sep or not label.isidentifier() or algorithm not in ALGORITHMS:
        raise ValueError(f"variant {text!r}: expected LABEL=ALGORITHM[:JSON] with ALGORITHM one of "
                         f"{', '.join(ALGORITHMS)}")
    if f"{algorithm}-{label}" in ALGORITHMS:
        raise ValueError(f"variant {text!r}: {algorithm}-{label} is an algorithm's name")
    overrides = json.loads(raw) if raw.strip() else {}
    if not isinstance(overrides, dict):
        raise ValueError(f"variant {text!r}: overrides must be a JSON object")
    return Variant(label, algorithm, overrides)


def parse_scale(text: str) -> dict[str, float]:
    """`sac=5,ppo=5` -> {"sac": 5.0, "ppo": 5.0}."""
    scale = {}
    for item in filter(None, (x.strip() for x in text.split(","))):
        algo, sep, value = item.partition("=")
        if not sep or algo not in ALGORITHMS or float(value) <= 0:
            raise ValueError(f"budget scale {item!r}: expected ALGORITHM=FACTOR with a positive factor")
        scale[algo] = float(value)
    return scale


def dataset_name(opts: ReproduceOptions, task: str) -> str:
    """The gateway-recorded dataset of one task on its current revision: a recording stores the rewards
    of the revision it was made on, so a new revision (docs/sim.md) records its own demonstrations."""
    return f"{dataset_base(opts, task)}-r{task_revision(task)}"


def dataset_base(opts: ReproduceOptions, task: str) -> str:
    """The dataset name without its revision: how the demonstrations are recorded."""
    return f"{opts.dataset_prefix}-{'spread-' if opts.spread else ''}{task}"


def without_revision(dataset: str) -> str:
    """``dataset`` without the revision suffix `dataset_name` adds (older names have none)."""
    return re.sub(r"-r\d+$", "", dataset)


def plan_jobs(opts: ReproduceOptions) -> list[Job]:
    """Every job of the comparison, the variants and the BC ablation, in that order per task."""
    jobs = []
    for task in opts.tasks:
        entries = [(algo, None) for algo in opts.algorithms] + [(v.algorithm, v) for v in opts.variants]
        for algo, variant in entries:
            jobs += [plan_job(opts, task, algo, variant, seed, opts.demos, "comparison") for seed in opts.seeds]
        if "bc" in opts.algorithms:
            for n in opts.ablation:
                if n != opts.demos:
                    jobs += [plan_job(opts, task, "bc", None, seed, n, "ablation") for seed in opts.seeds]
    return jobs


def plan_job(opts: ReproduceOptions, task: str, algo: str, variant: Variant | None, seed: int, n: int,
             role: str) -> Job:
    """The job of one result file: `algo` (or its `variant`) on `task` with `seed` and `n` demonstrations."""
    uses_demos = algo in DEMO_ALGORITHMS
    label = f"{algo}-{variant.label}" if variant else algo
    overrides = {**opts.overrides.get("all", {}), **opts.overrides.get(algo, {}),
                 **(variant.overrides if variant else {}), **(opts.overrides.get(label, {}) if variant else {})}
    if uses_demos:
        overrides["max_demos"] = n
    scaled = round((opts.bc_updates if algo == "bc" else opts.budget_steps) * opts.budget_scale.get(algo, 1.0))
    budget = int(overrides.pop(budget_field(algo), scaled))  # a variant or --set may name its own budget
    config = build_train_config(algorithm=algo, task=task, preset=opts.preset, budget_steps=budget,
                                overrides=overrides)
    key = ResultKey(task, algo, variant.label if variant else None, seed, n if uses_demos else None, role)  # type: ignore[arg-type]
    return Job(key=key, config=config, budget_steps=budget, overrides=overrides,
               variant_overrides=dict(variant.overrides) if variant else {},
               dataset=dataset_name(opts, task) if uses_demos else None)


def reproduces(summary: RunSummary, job: Job, final_episodes: int) -> bool:
    """True when `job` with a `final_episodes` final evaluation would produce `summary` (dataset and config)."""
    return summary.dataset == job.dataset and matches(summary, job.config, final_episodes)


def existing(job: Job, root: Path, final_episodes: int) -> RunSummary | None:
    """The job's result file when it exists and matches its config, dataset and final-evaluation size."""
    path = job.key.path(root)
    if not path.exists():
        return None
    summary = read_result(path)
    return summary if reproduces(summary, job, final_episodes) else None


def pending(jobs: list[Job], root: Path, final_episodes: int, force: bool = False) -> tuple[list[Job], list[Job]]:
    """Split `jobs` into (to run, already done); `force` redoes every one."""
    if force:
        return list(jobs), []
    todo, done = [], []
    for job in jobs:
        (done if existing(job, root, final_episodes) else todo).append(job)
    return todo, done
