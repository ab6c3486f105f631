"""`run_jobs` on a real database with a fake worker: files written as runs end, adoption, failures."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from sqlalchemy import func, select

from worker.bench import reproduce as rp
from worker.bench.plan import ReproduceOptions, pending, plan_jobs
from worker.bench.results import read_result
from worker.bench.summary import downsample

METRIC_POINTS = 450


class FakeWorker:
    """Stands in for Celery: every queued run is finished when the orchestrator reports progress."""

    def __init__(self, fail: set[str] = frozenset()) -> None:  # type: ignore[assignment]
        self.sent: list[int] = []
        self.fail = fail
        self.messages: list[str] = []

    def send(self, run) -> str:  # noqa: ANN001
        self.sent.append(run.id)
        return "msg"

    def event(self, job, message: str) -> None:  # noqa: ANN001
        self.messages.append(f"{job.key.label}-{job.key.seed}: {message}")

    def progress(self, finished: int, total: int, active: float) -> None:
        from backend.db.engine import session_scope
        from backend.db.models import Evaluation, Metric, Policy, Run, RunStatus

        with session_scope() as session:
            for run in session.scalars(select(Run).where(Run.status.in_(("queued", "running")))):
                start = datetime(2026, 12, 18, 1, 0, tzinfo=UTC)
                run.started_at, run.finished_at, run.worker = start, start + timedelta(seconds=90), "fake@test"
                if run.name in self.fail:
                    run.status, run.error = RunStatus.failed.value, "RuntimeError: boom\ntraceback"
                    continue
                run.status = RunStatus.succeeded.value
                if run.kind == "evaluate":
                    n = int(run.config["n_episodes"])
                    session.add(Evaluation(run_id=run.id, kind="evaluate", n_episodes=n, seed=run.seed,
                                           success_rate=0.5, success_ci_low=0.2, success_ci_high=0.8,
                                           mean_reward=12.0, details={"summary": {"mean_length": 42.0}}))
                    continue
                session.add(Policy(run_id=run.id, algorithm=run.algorithm, task=run.task, artifact_uri="file:///x",
                                   sha256="0" * 64))
                evals = [{"step": s, "wall_s": s / 10, "success_rate": s / 300, "mean_reward": float(s)}
                         for s in (100, 200, 300)]
                session.add(Evaluation(run_id=run.id, kind="final", step=300, n_episodes=2, success_rate=1.0,
                                       details={"evaluations": evals, "summary": {},
                                                "convergence": {"converged": False, "theta": 0.8, "window": 3}}))
                session.add_all(Metric(run_id=run.id, key=key, step=i, wall_time=float(i), value=float(i))
                                for key in ("charts/success_rate", "perf/env_steps_per_s", "eval/success_rate")
                                for i in range(METRIC_POINTS))


@pytest.fixture
def worker(dexlab_env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> FakeWorker:
    fake = FakeWorker()
    monkeypatch.setattr(rp, "send_run", fake.send)
    return fake


def _jobs(seeds: list[int]) -> list:
    return plan_jobs(ReproduceOptions(algorithms=["sac"], seeds=seeds, ablation=[], budget_steps=300, budget_scale={}))


def test_each_finished_run_is_written_with_its_own_final_evaluation(worker: FakeWorker, tmp_path: Path) -> None:
    jobs = _jobs([1, 2, 3])
    outcomes = rp.run_jobs(jobs, root=tmp_path, final_episodes=4, parallel=2, command="dexlab bench reproduce",
                           events=worker, poll=0)
    assert [o.error for o in outcomes] == ["", "", ""]
    summary = read_result(tmp_path / "bottle" / "sac-1.json")
    assert (summary.final.n_episodes, summary.final.successes, summary.final.seed) == (4, 2, 1_000_001)
    assert summary.final.mean_length == 42.0 and summary.final_episodes == 4
    assert summary.config == jobs[0].config and summary.budget_steps == 300
    assert summary.dataset is None and summary.dataset_digest is None  # SAC from scratch learns from no demos
    assert [p.step for p in summary.evaluations] == [100, 200, 300] and summary.best.step == 300
    assert list(summary.metrics) == ["charts/success_rate"]  # no throughput, evaluations kept apart
    assert len(summary.metrics["charts/success_rate"].step) == 200
    assert summary.machine.worker == "fake@test" and summary.wall_s == 90.0
    assert summary.finished_at == "2026-12-18T01:01:30Z"
    assert pending(jobs, tmp_path, 4) == ([], jobs)  # a second reproduce has nothing left to do
    assert any("wrote" in m and "2/4 successes" in m for m in worker.messages)


def test_an_interrupted_reproduce_adopts_its_queued_run_instead_of_queueing_another(worker: FakeWorker,
                                                                                      tmp_path: Path) -> None:
    from backend.db.engine import get_sessionmaker
    from backend.db.models import Run

    job = _jobs([7])[0]
    with get_sessionmaker()() as session:
        earlier = rp.queue_training(session, job).id
    worker.sent.clear()
    outcomes = rp.run_jobs([job], root=tmp_path, final_episodes=4, parallel=1, command="c", events=worker, poll=0)
    assert outcomes[0].path == tmp_path / "bottle" / "sac-7.json"
    assert read_result(outcomes[0].path).run_id == earlier
    with get_sessionmaker()() as session:
        assert session.scalar(select(func.count()).select_from(Run).where(Run.kind == "train")) == 1
    assert earlier not in worker.sent and len(worker.sent) == 1  # only the evaluation was sent


def test_a_failed_run_writes_no_file_and_the_others_go_on(worker: FakeWorker, tmp_path: Path) -> None:
    jobs = _jobs([1, 2])
    worker.fail = {jobs[0].run_name}
    outcomes = rp.run_jobs(jobs, root=tmp_path, final_episodes=4, parallel=1, command="c", events=worker, poll=0)
    failed, written = sorted(outcomes, key=lambda o: o.path is not None)
    assert failed.path is None and failed.error.endswith("failed: RuntimeError: boom")
    assert written.path is not None and written.path.exists()
    assert not (tmp_path / "bottle" / "sac-1.json").exists()


def test_downsample_keeps_short_curves_and_drops_non_finite_values() -> None:
    curve = downsample([1, 2, 3], [0.5, float("nan"), 0.123456])
    assert curve.step == [1, 3] and curve.value == [0.5, 0.1235]
    long = downsample(list(range(1000)), [float(i) for i in range(1000)], max_points=10)
    assert len(long.step) == 10 and long.value[0] == 49.5 and long.step[-1] == 950


def test_force_trains_again_instead_of_adopting_a_succeeded_run(worker: FakeWorker, tmp_path: Path) -> None:
    job = _jobs([3])[0]
    first = rp.run_jobs([job], root=tmp_path, final_episodes=4, parallel=1, command="c", events=worker, poll=0)
    again = rp.run_jobs([job], root=tmp_path, final_episodes=4, parallel=1, command="c", events=worker, poll=0)
    forced = rp.run_jobs([job], root=tmp_path, final_episodes=4, parallel=1, command="c", events=worker, poll=0,
                         reuse_finished=False)
    run_ids = [o[0].summary.run_id for o in (first, again, forced)]
    assert run_ids[0] == run_ids[1] != run_ids[2]


def test_reproduce_on_a_fresh_database_migrates_it_before_counting_demos(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from typer.testing import CliRunner

    import backend.cli.bench as bench_cli
    from tests.utils.stack import EMBEDDED, apply_env, stack_env
    from worker.bench.reproduce import usable_demos

    seen: list[int] = []

    def fake_run(todo, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        seen.append(usable_demos("repro-bottle"))  # "no such table" on an unmigrated database
        return []

    with stack_env(EMBEDDED, tmp_path) as env:
        apply_env(monkeypatch, env)
        monkeypatch.setattr(bench_cli, "_run", fake_run)
        out = CliRunner().invoke(bench_cli.bench_app, [
            "reproduce", "--algorithms", "bc", "--seeds", "42", "--ablation", "", "--no-report",
            "--results", str(tmp_path / "results")])
    assert out.exit_code == 0, out.output
    assert seen == [0]
