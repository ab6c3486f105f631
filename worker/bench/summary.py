"""Build a run's result-file summary from its database rows (run, evaluations, metric stream)."""

from __future__ import annotations

import math
import os
import platform
import subprocess
from collections import defaultdict
from collections.abc import Mapping
from datetime import UTC, datetime
from functools import cache
from pathlib import Path

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db.models import Evaluation, Metric, Run
from worker.bench.plan import Job
from worker.bench.results import (
    CodeVersion,
    Convergence,
    Curve,
    EvalPoint,
    FinalEvaluation,
    Machine,
    RunSummary,
    task_revision,
)

MAX_POINTS = 200
"""Points kept per training metric."""
SKIPPED_PREFIXES = ("perf/", "eval/")
"""Throughput is not a result; evaluations are kept in full as `evaluations`."""


def downsample(steps: list[int], values: list[float], max_points: int = MAX_POINTS) -> Curve:
    """At most `max_points` points: means of consecutive equal-size buckets, 4 significant digits."""
    pairs = [(s, v) for s, v in zip(steps, values, strict=True) if math.isfinite(v)]
    if len(pairs) > max_points:
        buckets = np.array_split(np.asarray(pairs, dtype=float), max_points)
        pairs = [(round(b[:, 0].mean()), float(b[:, 1].mean())) for b in buckets]
    return Curve(step=[int(s) for s, _ in pairs], value=[float(f"{v:.4g}") for _, v in pairs])


def metric_curves(session: Session, run_id: int, max_points: int = MAX_POINTS) -> dict[str, Curve]:
    """Every training metric of a run except throughput and evaluations, downsampled."""
    rows = session.execute(select(Metric.key, Metric.step, Metric.value).where(Metric.run_id == run_id)
                           .order_by(Metric.key, Metric.step))
    series: dict[str, tuple[list[int], list[float]]] = defaultdict(lambda: ([], []))
    for key, step, value in rows:
        if not key.startswith(SKIPPED_PREFIXES):
            series[key][0].append(int(step))
            series[key][1].append(float(value))
    return {key: downsample(s, v, max_points) for key, (s, v) in sorted(series.items())}


def summarise(session: Session, job: Job, run: Run, eval_run: Run, *, final_episodes: int,
              command: str) -> RunSummary:
    """The result-file summary of a finished training run and its finished final-evaluation run."""
    train_eval = session.scalar(select(Evaluation).where(Evaluation.run_id == run.id, Evaluation.kind == "final"))
    final = session.scalar(select(Evaluation).where(Evaluation.run_id == eval_run.id))
    if train_eval is None or final is None:
        raise ValueError(f"run {run.id}: no final evaluation (training {train_eval}, evaluation {final})")
    details = train_eval.details or {}
    points = [EvalPoint(step=int(e["step"]), wall_s=float(e["wall_s"]), success_rate=float(e["success_rate"]),
                        mean_reward=float(e["mean_reward"])) for e in details.get("evaluations", [])]
    conv = details.get("convergence") or {}
    theta = float(conv.get("theta", run.config.get("convergence_threshold", 0.8)))
    summary = (final.details or {}).get("summary", {})
    return RunSummary(
        task=run.task, task_revision=task_revision(run.task), algorithm=run.algorithm, variant=job.key.variant,
        variant_overrides=job.variant_overrides,
        seed=run.seed, n_demos=job.key.n_demos, role=job.key.role, preset=run.preset, budget_steps=job.budget_steps,
        config=run.config, final_episodes=final_episodes,
        final=FinalEvaluation(
            n_episodes=final.n_episodes, successes=round(final.success_rate * final.n_episodes),
            success_rate=final.success_rate, success_ci_low=final.success_ci_low,
            success_ci_high=final.success_ci_high, mean_reward=final.mean_reward, std_reward=final.std_reward,
            collision_rate=final.collision_rate, contact_rate=final.contact_rate,
            mean_length=summary.get("mean_length"), dropped_rate=summary.get("dropped_rate"), seed=final.seed),
        best=max(points, key=lambda p: p.success_rate, default=None), evaluations=points,
        convergence=Convergence(converged=bool(conv.get("converged", False)), step=conv.get("step"),
                                wall_s=conv.get("wall_s"), evaluations=conv.get("evaluations"), theta=theta,
                                window=int(conv.get("window", 3))),
        metrics=metric_curves(session, run.id),
        wall_s=max(_duration(run), points[-1].wall_s if points else 0.0), eval_wall_s=_duration(eval_run),
        dataset=job.dataset, dataset_digest=_demo_digest(run), code=code_version(),
        machine=Machine(host=platform.node(), worker=run.worker, processor=processor(), cores=os.cpu_count() or 0,
                        platform=platform.platform(), cpu=cpu_signature(), numerics=numerics()),
        run_id=run.id, eval_run_id=eval_run.id,
        finished_at=_utc(eval_run.finished_at),
        command=command)


def _demo_digest(run: Run) -> str | None:
    """The digest of the demonstrations `run` learned from, loaded as its training job loaded them."""
    from worker.jobs.training import load_demonstrations

    demos = load_demonstrations(run)
    return None if demos is None else demos.digest()


def _utc(moment: datetime | None) -> str:
    """ISO 8601 in UTC with a Z; SQLite gives naive datetimes (stored as UTC), PostgreSQL aware ones."""
    if moment is None:
        return ""
    moment = moment.astimezone(UTC) if moment.tzinfo else moment.replace(tzinfo=UTC)
    return moment.strftime("%Y-%m-%dT%H:%M:%SZ")


def _duration(run: Run) -> float:
    if run.started_at is None or run.finished_at is None:
        return 0.0
    return (run.finished_at - run.started_at).total_seconds()


@cache
def code_version() -> CodeVersion:
    """The checkout's commit, and whether tracked files differ from it."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                    capture_output=True, text=True, check=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        return CodeVersion(commit="unknown", dirty=False)
    return CodeVersion(commit=commit, dirty=dirty)


def _cpuinfo() -> dict[str, str]:
    """The first processor's fields of /proc/cpuinfo ({} where there is none)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in text.split("\n\n", 1)[0].splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields[key.strip()] = value.strip()
    return fields


@cache
def cpu_signature() -> str | None:
    """This machine's `describe_cpu`."""
    return describe_cpu(_cpuinfo())


def describe_cpu(info: Mapping[str, str]) -> str | None:
    """Vendor, family/model and widest vector unit of a /proc/cpuinfo entry, e.g. "AuthenticAMD 25/1 avx2"
    (None without a vendor)."""
    if not info.get("vendor_id"):
        return None
    flags = set(info.get("flags", "").split())
    vector = next((f for f in ("avx512f", "avx2", "avx", "sse2") if f in flags), "none")
    return f"{info['vendor_id']} {info.get('cpu family', '?')}/{info.get('model', '?')} {vector}"


@cache
def numerics() -> str:
    """The widest numpy dispatch target enabled here and torch's CPU capability, e.g. "numpy X86_V4, torch
    AVX512"; `NPY_DISABLE_CPU_FEATURES` and `ATEN_CPU_CAPABILITY` lower them (docs/results.md D28)."""
    import torch
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    enabled = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    return f"numpy {enabled[-1] if enabled else 'baseline'}, torch {torch.backends.cpu.get_cpu_capability()}"


@cache
def processor() -> str:
    """The CPU model (from /proc/cpuinfo where there is one)."""
    return _cpuinfo().get("model name") or platform.processor() or platform.machine()
