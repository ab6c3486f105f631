"""The training job: demos from the database, `worker.learn.runner`, then policy and evaluation rows."""

from __future__ import annotations

import pathlib

from backend.db.engine import get_sessionmaker
from backend.db.models import Dataset, Evaluation, Run
from backend.store.episodes import load_training_arrays
from backend.store.metrics import delete_points_from
from worker.jobs.artifacts import register_policy, run_dir
from worker.jobs.progress import ProgressChannel, RunCancelled


class ChannelHooks:
    """Adapts the learning runner's hooks onto the run's progress channel."""

    def __init__(self, run: Run, channel: ProgressChannel) -> None:
        self.run, self.channel = run, channel
        self._resumed = run.attempts > 1
        self._first_log = True

    def log_metrics(self, step: int, metrics: dict[str, float]) -> None:
        """Stream metrics; a resumed run first drops points logged after its last checkpoint."""
        if self._first_log and self._resumed:
            with get_sessionmaker()() as session:
                delete_points_from(session, self.run.id, step)
                session.commit()
        self._first_log = False
        self.channel.log_metrics(step, metrics)

    def progress(self, done_steps: int, total_steps: int) -> None:
        """Report progress in steps."""
        self.channel.report(done_steps, total_steps, f"step {done_steps:,}/{total_steps:,}")

    def should_stop(self) -> bool:
        """True once cancellation was requested."""
        return self.channel.should_stop()

    def on_checkpoint(self, step: int, path: pathlib.Path) -> None:
        """Make every metric up to a checkpoint durable before the next one is produced."""
        self.channel.flush()


def load_demonstrations(run: Run):  # noqa: ANN201 - Demonstrations | None
    """The run's expert data: complete, success-labelled episodes of its dataset."""
    from worker.learn.demos import Demonstrations

    if run.dataset_id is None:
        return None
    with get_sessionmaker()() as session:
        dataset = session.get(Dataset, run.dataset_id)
        limit = run.config.get("max_demos")
        episodes = load_training_arrays(session, dataset.name, limit=limit)
    return Demonstrations.from_episode_arrays(episodes) if episodes else None


def run_training_job(run: Run, channel: ProgressChannel) -> dict[str, float]:
    """Train, then register the policy and the final evaluation; raise RunCancelled when stopped."""
    from backend.runs_service import JOB_KEYS
    from worker.learn.runner import run_training

    algo_config = {k: v for k, v in run.config.items() if k not in JOB_KEYS}
    result = run_training(algo=run.algorithm, task=run.task, config=algo_config, seed=run.seed,
                          demos=load_demonstrations(run), hooks=ChannelHooks(run, channel),
                          checkpoint_dir=run_dir(run.id) / "checkpoints",
                          device=str(run.config.get("device", "auto")))
    if result.status == "cancelled":
        raise RunCancelled(f"run {run.id} cancelled at step {result.step}")
    channel.flush()
    with get_sessionmaker()() as session:
        run = session.get(Run, run.id)
        policy = register_policy(session, run, result.policy_bytes, result.policy_config)
        summary = result.evaluation or {}
        conv = result.convergence or {}
        session.add(Evaluation(
            run_id=run.id, policy_id=policy.id, kind="final", step=result.step,
            n_episodes=int(summary.get("n_episodes", 0)), seed=run.seed,
            success_rate=_num(summary.get("success_rate")), success_ci_low=_num(summary.get("success_ci_low")),
            success_ci_high=_num(summary.get("success_ci_high")), mean_reward=_num(summary.get("mean_reward")),
            std_reward=_num(summary.get("std_reward")), collision_rate=_num(summary.get("collision_rate")),
            contact_rate=_num(summary.get("contact_rate")), converged=bool(conv.get("converged", False)),
            convergence_step=conv.get("step"), convergence_wall_s=conv.get("wall_s"),
            details={"convergence": conv, "evaluations": result.evaluations, "summary": summary}))
        session.commit()
    return {"step": float(result.step), "success": _num(summary.get("success_rate"))}


def _num(value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return 0.0
    return number if number == number else 0.0
