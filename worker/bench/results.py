"""Committed result files: one JSON summary per finished reproduction run, versioned and written atomically.

Layout: ``benchmarks/results/<task>/<label>-<seed>.json`` for the comparison (``label`` is the algorithm,
or ``<algorithm>-<variant>`` for a named variant such as ``cl-sac-nocl``) and
``benchmarks/results/<task>/bc-<n>demos-<seed>.json`` for BC ablation runs whose demo count differs
from the comparison's. The report reads these files alone; no database is needed.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict

SCHEMA_VERSION = 1
"""Bumped whenever a field changes meaning; files of another version are refused, never guessed at."""

DEFAULT_ROOT = Path("benchmarks/results")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FinalEvaluation(_Model):
    """The deterministic policy over `n_episodes` seeded episodes (reset seeds `seed`, `seed` + 1, ...)."""

    n_episodes: int
    successes: int
    success_rate: float
    success_ci_low: float
    """95 % Wilson interval of the success rate."""
    success_ci_high: float
    mean_reward: float
    std_reward: float
    collision_rate: float
    contact_rate: float
    mean_length: float | None = None
    dropped_rate: float | None = None
    """Episodes that lifted the object 2 cm or more and ended without success (None: written before it)."""
    seed: int


class EvalPoint(_Model):
    """One periodic evaluation during training (the run's `eval_episodes` episodes)."""

    step: int
    wall_s: float
    success_rate: float
    mean_reward: float


class Convergence(_Model):
    """First evaluation reaching `theta` and holding it for `window` evaluations (censored if none)."""

    converged: bool
    step: int | None = None
    wall_s: float | None = None
    evaluations: int | None = None
    theta: float
    window: int


class Curve(_Model):
    """A training metric downsampled to at most a few hundred (step, bucket mean) points."""

    step: list[int]
    value: list[float]


class CodeVersion(_Model):
    commit: str
    """`git rev-parse HEAD` of the tree that queued the run ("unknown" outside a checkout)."""
    dirty: bool
    """Tracked files differed from the commit."""


class Machine(_Model):
    host: str
    worker: str | None
    """The Celery worker that trained the run."""
    processor: str
    cores: int
    platform: str
    cpu: str | None = None
    """CPU vendor, family, model and widest vector unit (e.g. "AuthenticAMD 25/1 avx2"): two machines that
    both say "AMD EPYC" have recorded the same placements as different demonstrations (docs/results.md D27);
    None in files from before the field."""
    numerics: str | None = None
    """The vector code paths numpy and torch dispatched to in the process that wrote the file, e.g. "numpy
    X86_V3, torch AVX2": they, not the CPU, decide which recording the gateway makes and the training's last
    bits (docs/results.md D28); None in files from before the field."""


class RunSummary(_Model):
    """Everything the report needs about one finished run, and what it was run with."""

    schema_version: Literal[1] = SCHEMA_VERSION
    task: str
    task_revision: int = 1
    """The task's `revision` when the run was made (files from before the field existed were revision 1);
    `dexlab bench reproduce` redoes a file whose revision is older than the task's."""
    algorithm: str
    variant: str | None = None
    """Label of a named variant (e.g. "nocl"); its overrides are in `variant_overrides`."""
    variant_overrides: dict[str, Any] = {}
    seed: int
    n_demos: int | None
    """Demonstrations the run learned from (None for SAC and PPO from scratch)."""
    role: Literal["comparison", "ablation"]
    """comparison: Table IV and the ablation; ablation: BC at another demo count (Table III only)."""
    preset: str
    budget_steps: int
    """Environment steps (BC: gradient updates)."""
    config: dict[str, Any]
    """The run's full resolved config, as stored on its database row."""
    final_episodes: int
    """Episodes asked of the final evaluation (the match check compares it)."""
    final: FinalEvaluation
    best: EvalPoint | None
    evaluations: list[EvalPoint]
    convergence: Convergence
    metrics: dict[str, Curve]
    wall_s: float
    """Training wall-clock seconds, periodic evaluations included (the runner's clock, summed over resumes)."""
    eval_wall_s: float
    """Wall-clock seconds of the final evaluation job."""
    dataset: str | None
    dataset_digest: str | None = None
    """`Demonstrations.digest` of the demonstrations the run learned from: files of one dataset name with
    different digests learned from different recordings (None: no demonstrations, or a file older than the
    field)."""
    code: CodeVersion
    machine: Machine
    run_id: int
    eval_run_id: int
    finished_at: str
    """ISO 8601 UTC time the final evaluation finished."""
    command: str
    """The `dexlab bench reproduce` command line that produced the file."""

    @property
    def key(self) -> ResultKey:
        return ResultKey(self.task, self.algorithm, self.variant, self.seed, self.n_demos, self.role)


@dataclass(frozen=True)
class ResultKey:
    """What identifies one result file."""

    task: str
    algorithm: str
    variant: str | None
    seed: int
    n_demos: int | None
    role: Literal["comparison", "ablation"]

    @property
    def label(self) -> str:
        """Algorithm, or algorithm-variant."""
        return f"{self.algorithm}-{self.variant}" if self.variant else self.algorithm

    def path(self, root: Path) -> Path:
        """Where this run's file lives under `root`."""
        demos = f"{self.n_demos}demos-" if self.role == "ablation" else ""
        return root / self.task / f"{self.label}-{demos}{self.seed}.json"


def canonical(value: Any) -> Any:  # noqa: ANN401 - any JSON-able value
    """`value` as JSON would give it back (tuples become lists), so configs compare by content."""
    return json.loads(json.dumps(value, sort_keys=True))


def task_revision(task: str) -> int:
    """The current revision of `task`'s episodes (see `Task.revision`)."""
    from worker.sim.tasks import TASK_CLASSES

    return TASK_CLASSES[task].revision


def is_stale(summary: RunSummary) -> bool:
    """True when the file was made on an older revision of its task than the code's."""
    return summary.task_revision < task_revision(summary.task)


def matches(summary: RunSummary, config: dict[str, Any], final_episodes: int) -> bool:
    """True when `summary` is what a run of `config` with a `final_episodes` evaluation would produce.

    The config is the full resolved one (preset values, budget, overrides, demo count), so a file is
    redone when any of them, or a preset default in the code, changed since it was written; and when
    the task's episodes changed since (`task_revision`).
    """
    if is_stale(summary):
        return False
    stored, wanted = canonical(summary.config), canonical(config)
    added = {k: v for k, v in wanted.items() if k not in stored}
    if added != _at_defaults(wanted.get("algorithm"), added):
        return False
    return summary.final_episodes == final_episodes and stored == {k: v for k, v in wanted.items() if k not in added}


def config_defaults(algorithm: Any) -> dict[str, Any]:  # noqa: ANN401 - a JSON value
    """The defaults of `algorithm`'s config class, as JSON gives them back (empty for an unknown algorithm)."""
    from worker.learn.config import CONFIG_CLASSES

    cls = CONFIG_CLASSES.get(algorithm)
    if cls is None:
        return {}
    return {f.name: canonical(f.default) for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}


def _at_defaults(algorithm: Any, fields: dict[str, Any]) -> dict[str, Any]:  # noqa: ANN401 - a JSON value
    """The entries of `fields` at their config class's default: config fields added to the code since a
    file was written, which leave its runs as they were (a new knob's default keeps the old behaviour)."""
    defaults = config_defaults(algorithm)
    return {k: v for k, v in fields.items() if k in defaults and defaults[k] == v}


def read_result(path: Path) -> RunSummary:
    """Parse and validate one result file; the error names the file."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable JSON file ({exc})") from None
    if data.get("schema_version") != SCHEMA_VERSION:
        raise ValueError(f"{path}: schema_version {data.get('schema_version')!r}, this code reads {SCHEMA_VERSION}")
    try:
        summary = RunSummary.model_validate(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if summary.key.path(path.parent.parent).name != path.name or summary.task != path.parent.name:
        raise ValueError(f"{path}: its content belongs in {summary.key.path(path.parent.parent)}")
    return summary


def load_results(root: Path = DEFAULT_ROOT, tasks: list[str] | None = None) -> list[RunSummary]:
    """Every result file under `root` (optionally only `tasks`), sorted by path."""
    paths = sorted(root.glob("*/*.json"))
    return [read_result(p) for p in paths if tasks is None or p.parent.name in tasks]


def write_result(summary: RunSummary, root: Path = DEFAULT_ROOT) -> Path:
    """Write `summary` to its path atomically (temp file, fsync, rename): a reader never sees half a file."""
    path = summary.key.path(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = _dumps(summary.model_dump(mode="json"))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # a committed file, not mkstemp's private 0600
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return path


def _dumps(data: dict[str, Any]) -> str:
    """JSON with one line per top-level field and per entry of `config` and `metrics` (readable diffs)."""
    lines = []
    for key, value in data.items():
        if key in ("config", "metrics") and value:
            inner = ",\n".join(f"    {json.dumps(k)}: {json.dumps(v)}" for k, v in value.items())
            lines.append(f"  {json.dumps(key)}: {{\n{inner}\n  }}")
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"
