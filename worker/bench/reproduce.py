"""`dexlab bench reproduce`: record demos through the gateway, train and evaluate every job on Celery workers.

The comparison runs on dexlab itself: the simulated headset streams the scripted expert to a real
gateway, which records the demonstrations; every job of `worker.bench.plan` is a queued training run
on real workers, then a queued final evaluation of the policy it exported; as each evaluation ends,
its summary is written to the job's committed result file (`worker.bench.results`).
"""

from __future__ import annotations

import fcntl
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from sqlalchemy import ColumnElement, func, select
from sqlalchemy.orm import Session

from backend.config import get_settings
from backend.db.engine import get_sessionmaker, session_scope
from backend.db.models import Dataset, Episode, EpisodeLabel, EpisodeStatus, Policy, Run, RunStatus, Scope
from backend.runs_service import create_run, create_training_run
from backend.security import create_token
from worker.bench.plan import Job, ReproduceOptions
from worker.bench.results import RunSummary, canonical, write_result
from worker.bench.summary import summarise
from worker.jobs.dispatch import send_run
from worker.learn.evaluation import EVAL_SEED_OFFSET

DEXLAB = [sys.executable, "-m", "backend.cli"]


def _episodes(dataset: str, *where: ColumnElement[bool]) -> int:
    with get_sessionmaker()() as session:
        return int(session.scalar(select(func.count()).select_from(Episode).join(Dataset).where(
            Dataset.name == dataset, *where)) or 0)


def usable_demos(dataset: str) -> int:
    """Complete, success-labelled episodes of `dataset`."""
    return _episodes(dataset, Episode.status == EpisodeStatus.complete.value,
                     Episode.label == EpisodeLabel.success.value)


def recorded_episodes(dataset: str) -> int:
    """Every episode recorded into `dataset`, whatever its status or label."""
    return _episodes(dataset)


DEMO_POOL = max(ReproduceOptions().ablation)
"""Demos a spread dataset holds after its second batch (Table III's largest count) unless a run asks for more."""


def next_batch(have: int, count: int, demos: int, spread: bool) -> int:
    """Episodes of the next recording batch of a dataset holding `have` usable demos, of `count` wanted.

    A spread batch is one grid, so a dataset's placements depend on its batch sizes: the first batch is
    always the main demo count's grid and the second one grid up to DEMO_POOL (or `count`, if more), in
    whatever order runs ask for them, so the same demos come out wherever and by whichever process they
    were recorded (2026-12-24: a Table III run that asked for 50 first made the ball's 15 another recording).
    A consecutive batch takes two spares.
    """
    if not spread:
        return count - have + 2
    return (demos if have < demos else max(DEMO_POOL, count)) - have


def demo_seed(recorded: int) -> int:
    """The sim-headset seed of the next recording batch: its episodes reset from demo_seed * 1000 on.

    Until 2026-12-18 this was 1000 * (recorded + 1), whose reset seeds 1,000,000 + k are the evaluation
    seeds of run seeds 0, 1, ...: those runs were evaluated partly on their own demonstrations. Now the
    reset seeds stay below EVAL_SEED_OFFSET, which no evaluation of a non-negative run seed reaches.
    """
    seed = recorded + 1
    if (seed + 1) * 1000 > EVAL_SEED_OFFSET:
        raise ValueError(f"{recorded} demos recorded: the next batch would reach the evaluation seeds")
    return seed


@contextmanager
def recording_lock(dataset: str) -> Iterator[None]:
    """Hold `dataset`'s recording lock (a file lock under the data dir): two reproduce processes on one machine
    that need the same dataset record it once, the second waiting and then finding the demos there."""
    path = get_settings().data_dir / "locks" / f"record-{re.sub(r'[^A-Za-z0-9._-]', '_', dataset)}.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as handle:  # closing the file releases the lock
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield


def record_demos(jobs: list[Job], opts: ReproduceOptions, log_dir: Path,
                 say: Callable[[str], None]) -> dict[str, dict[str, int]]:
    """Make sure each dataset `jobs` learn from holds enough successful gateway-recorded demos; returns counts."""
    needed: dict[str, tuple[str, int]] = {}
    for job in jobs:
        if job.dataset is not None and job.key.n_demos:
            have = needed.get(job.dataset, (job.key.task, 0))[1]
            needed[job.dataset] = (job.key.task, max(have, job.key.n_demos))
    gateway, url, token = None, "", None
    stats: dict[str, dict[str, int]] = {}
    try:
        for name, (task, count) in needed.items():
            with recording_lock(name):
                have, recorded = usable_demos(name), 0
                while have < count:
                    before = recorded_episodes(name)
                    if gateway is None:
                        with session_scope() as session:
                            token = create_token(session, scope=Scope.write, name="bench-reproduce")[1]
                        gateway, url = start_gateway(log_dir / "gateway.log")
                    batch = next_batch(have, count, opts.demos, opts.spread)
                    say(f"recording {batch} demos of {task} through the gateway into {name!r}")
                    subprocess.run([*DEXLAB, "sim-headset", "--task", task, "--dataset", name, "--episodes",
                                    str(batch), "--rate", str(opts.headset_rate), "--fast", "--url", url,
                                    "--token", str(token),
                                    "--seed", str(demo_seed(before)), *(["--spread"] if opts.spread else [])],
                                   check=True)
                    recorded += batch
                    have = usable_demos(name)
            stats[task] = {"usable": have, "recorded_now": recorded}
    finally:
        if gateway is not None:
            stop_process(gateway)
    return stats


@dataclass
class Outcome:
    """How one job ended: its result file written, or the run or its evaluation did not succeed."""

    job: Job
    path: Path | None = None
    summary: RunSummary | None = None
    error: str = ""


@dataclass
class _Slot:
    job: Job
    train_id: int
    eval_id: int | None = None


class Events(Protocol):
    """What `run_jobs` tells its caller while it works."""

    def event(self, job: Job, message: str) -> None: ...

    def progress(self, finished: int, total: int, active: float) -> None: ...


def eval_run_name(train_id: int, episodes: int) -> str:
    """Name of the final-evaluation run of training run `train_id`."""
    return f"repro-eval-{train_id}-n{episodes}"


def adopt_training(session: Session, job: Job, finished: bool = True) -> Run | None:
    """The newest queued, running (or, if `finished`, succeeded) bench run of `job` with the same config."""
    statuses = _LIVE if finished else _LIVE[:2]
    runs = session.scalars(select(Run).where(Run.name == job.run_name, Run.kind == "train", Run.created_by == "bench",
                                             Run.status.in_(statuses)).order_by(Run.id.desc()))
    return next((r for r in runs if canonical(r.config) == canonical(job.config)), None)


def adopt_evaluation(session: Session, train_id: int, episodes: int) -> Run | None:
    """The newest live final-evaluation run of `train_id`."""
    return session.scalar(select(Run).where(Run.name == eval_run_name(train_id, episodes), Run.kind == "evaluate",
                                            Run.status.in_(_LIVE)).order_by(Run.id.desc()).limit(1))


_LIVE = (RunStatus.queued.value, RunStatus.running.value, RunStatus.succeeded.value)


def queue_training(session: Session, job: Job) -> Run:
    """Insert and send the training run of `job`."""
    k = job.key
    run = create_training_run(session, algorithm=k.algorithm, task=k.task, seed=k.seed,
                              preset=job.config["preset"], dataset=job.dataset, budget_steps=job.budget_steps,
                              overrides=job.overrides, name=job.run_name, created_by="bench")
    send_run(run)
    return run


def queue_evaluation(session: Session, run: Run, episodes: int) -> Run:
    """Insert and send the final evaluation of `run`'s exported policy over `episodes` episodes.

    Its reset seeds start at the run's seed + 1,000,000, where the run's periodic evaluations start, so
    the first episodes are those of the curve's last point.
    """
    policy = session.scalar(select(Policy).where(Policy.run_id == run.id).order_by(Policy.id.desc()).limit(1))
    if policy is None:
        raise ValueError(f"run {run.id} exported no policy")
    ev = create_run(session, kind="evaluate", algorithm=run.algorithm, task=run.task, seed=run.seed + EVAL_SEED_OFFSET,
                    config={"policy_id": policy.id, "n_episodes": episodes, "steps": episodes},
                    name=eval_run_name(run.id, episodes), created_by="bench")
    send_run(ev)
    return ev


def run_jobs(jobs: list[Job], *, root: Path, final_episodes: int, parallel: int, command: str, events: Events,
             reuse_finished: bool = True, poll: float = 5.0) -> list[Outcome]:
    """Train and evaluate every job, writing each result file as soon as its evaluation ends.

    At most `parallel` jobs are queued at a time (plus runs adopted from an interrupted reproduce), so a
    finished run's evaluation is next in line and an interruption leaves little in the queue. Queued and
    running runs of a job are adopted, succeeded ones too unless `reuse_finished` is False (--force).
    """
    todo, active, outcomes = list(jobs), [], []
    with get_sessionmaker()() as session:
        for job in list(todo):
            run = adopt_training(session, job, finished=reuse_finished)
            if run is not None:
                todo.remove(job)
                ev = adopt_evaluation(session, run.id, final_episodes)
                active.append(_Slot(job, run.id, ev.id if ev else None))
                events.event(job, f"resuming run {run.id} ({run.status})")
    while todo or active:
        with get_sessionmaker()() as session:
            while todo and len(active) < parallel:
                job = todo.pop(0)
                try:
                    active.append(_Slot(job, queue_training(session, job).id))
                except ValueError as exc:  # e.g. its dataset vanished: this job fails, the others go on
                    outcomes.append(_failed(job, f"not queued: {exc}", events))
                    continue
                events.event(job, f"queued run {active[-1].train_id}")
            fraction = 0.0
            for slot in list(active):
                done = _advance(session, slot, final_episodes, root, command, events)
                if done is not None:
                    active.remove(slot)
                    outcomes.append(done)
                else:
                    fraction += 1.0 if slot.eval_id else float(session.get(Run, slot.train_id).progress)
        events.progress(len(outcomes), len(jobs), fraction)
        if todo or active:
            time.sleep(poll)
    return outcomes


def _advance(session: Session, slot: _Slot, episodes: int, root: Path, command: str,
             events: Events) -> Outcome | None:
    """Move one job on (queue its evaluation, write its file); its Outcome once it is over."""
    run = session.get(Run, slot.train_id)
    if slot.eval_id is None:
        if run.status == RunStatus.succeeded.value:
            try:
                slot.eval_id = queue_evaluation(session, run, episodes).id
            except ValueError as exc:
                return _failed(slot.job, f"run {run.id}: {exc}", events)
            events.event(slot.job, f"run {run.id} trained, evaluating over {episodes} episodes")
        elif RunStatus(run.status).finished:
            return _failed(slot.job, f"run {run.id} {run.status}: {_first_line(run.error)}", events)
        return None
    ev = session.get(Run, slot.eval_id)
    if ev.status == RunStatus.succeeded.value:
        try:
            summary = summarise(session, slot.job, run, ev, final_episodes=episodes, command=command)
        except ValueError as exc:
            return _failed(slot.job, str(exc), events)
        path = write_result(summary, root)
        f = summary.final
        events.event(slot.job, f"wrote {path}: {f.successes}/{f.n_episodes} successes")
        return Outcome(slot.job, path, summary)
    if RunStatus(ev.status).finished:
        return _failed(slot.job, f"evaluation run {ev.id} {ev.status}: {_first_line(ev.error)}", events)
    return None


def _first_line(text: str | None) -> str:
    return (text or "").splitlines()[0] if text else "no error recorded"


def _failed(job: Job, error: str, events: Events) -> Outcome:
    events.event(job, error)
    return Outcome(job, error=error)


def start_workers(count: int, log_dir: Path) -> list[subprocess.Popen[bytes]]:
    """Start `count` worker processes for the reproduction (one torch thread each)."""
    return [_spawn(["worker", "--name", f"bench-{i}@%h", "--loglevel", "WARNING"], log_dir / f"worker-{i}.log")
            for i in range(count)]


def free_port() -> int:
    """A TCP port on 127.0.0.1 nothing listens on now (the kernel's pick)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def start_gateway(log: Path, timeout_s: float = 30.0) -> tuple[subprocess.Popen[bytes], str]:
    """A gateway of this reproduction's own on a free port, once it accepts connections; returns it and its URL.

    Its own port, not DEXLAB_GATEWAY_PORT: the gateway binds with SO_REUSEPORT, so a second reproduction
    on the same port would share the first one's connections and lose them when the first stops it."""
    port = free_port()
    proc = _spawn(["gateway", "--host", "127.0.0.1", "--port", str(port)], log)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the gateway exited with status {proc.returncode} before it listened; see {log}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            return proc, f"ws://127.0.0.1:{port}"
        except OSError:
            time.sleep(0.2)
    stop_process(proc)
    raise RuntimeError(f"the gateway did not listen on port {port} within {timeout_s:.0f} s; see {log}")


def _spawn(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    log.parent.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen([*DEXLAB, *args], stdout=open(log, "ab"), stderr=subprocess.STDOUT,  # noqa: SIM115
                            start_new_session=True, env={**os.environ, "OMP_NUM_THREADS": "1"})


def stop_process(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def log_dir() -> Path:
    """Where the reproduction's child processes write their logs."""
    return Path(get_settings().data_dir) / "bench" / "logs"
