"""The evaluation job: run a stored policy deterministically over N seeded episodes."""

from __future__ import annotations

from backend.db.engine import get_sessionmaker
from backend.db.models import Evaluation, Policy, Run
from worker.jobs.artifacts import read_policy
from worker.jobs.progress import ProgressChannel, RunCancelled


def run_evaluation(run: Run, channel: ProgressChannel) -> dict[str, float]:
    """Evaluate `config.policy_id` on the run's task and store an Evaluation row."""
    import worker.sim
    from worker.learn.evaluation import evaluate
    from worker.learn.policy import LoadedPolicy

    n_episodes = int(run.config.get("n_episodes", 20))
    with get_sessionmaker()() as session:
        policy = session.get(Policy, int(run.config["policy_id"]))
        if policy is None:
            raise ValueError(f"policy {run.config['policy_id']} does not exist")
        weights, config = read_policy(policy)
    loaded = LoadedPolicy.from_bytes(weights, config)
    channel.report(0, n_episodes, "evaluating")
    summary = evaluate(loaded.act, lambda _seed: worker.sim.make_env(run.task), n_episodes, run.seed,
                       should_stop=channel.should_stop).to_dict()
    if channel.should_stop():
        raise RunCancelled(f"run {run.id} cancelled")
    with get_sessionmaker()() as session:
        session.add(Evaluation(run_id=run.id, policy_id=policy.id, kind="evaluate", n_episodes=summary["n_episodes"],
                               seed=run.seed, success_rate=summary["success_rate"],
                               success_ci_low=summary["success_ci_low"], success_ci_high=summary["success_ci_high"],
                               mean_reward=summary["mean_reward"], std_reward=summary["std_reward"],
                               collision_rate=summary["collision_rate"], contact_rate=summary["contact_rate"],
                               details={"summary": summary}))
        session.commit()
    channel.report(n_episodes, n_episodes, "evaluated")
    return {"success": float(summary["success_rate"])}
