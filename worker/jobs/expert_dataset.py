"""Record scripted-expert episodes straight into a dataset (no headset; for bootstrapping and tests)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from backend.db.engine import session_scope
from backend.db.models import EpisodeLabel
from backend.store.episodes import save_episode

REWARD_TERMS = ("dist", "smooth", "succ", "pose")
EVENTS = ("success", "collision", "contact")


def rollout_expert(task: str, seed: int) -> tuple[dict[str, np.ndarray], bool]:
    """One expert episode as storage arrays, and whether it succeeded."""
    import worker.sim
    from worker.sim.env import CONTROL_HZ
    from worker.sim.expert import ScriptedExpert

    env = worker.sim.make_env(task)
    expert = ScriptedExpert(env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    states, next_states, actions, rewards, dones, successes = [], [], [], [], [], []
    terms: dict[str, list[float]] = {t: [] for t in REWARD_TERMS}
    events: dict[str, list[bool]] = {e: [] for e in EVENTS}
    done = False
    while not done:
        action = np.asarray(expert.act(obs), dtype=np.float32)
        states.append(obs)
        actions.append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        next_states.append(obs)
        done = terminated or truncated
        rewards.append(reward)
        dones.append(done)
        successes.append(bool(info["success"]))
        for term in REWARD_TERMS:
            terms[term].append(float(info[f"reward/{term}"]))
        for event in EVENTS:
            events[event].append(bool(info[event]))
    env.close()
    t = len(actions)
    arrays = {
        "observation.state": np.asarray(states, dtype=np.float32),
        "next.observation.state": np.asarray(next_states, dtype=np.float32),
        "action": np.asarray(actions, dtype=np.float32),
        "next.reward": np.asarray(rewards, dtype=np.float32),
        "next.done": np.asarray(dones, dtype=bool),
        "next.success": np.asarray(successes, dtype=bool),
        "timestamp": np.arange(t, dtype=np.float64) / CONTROL_HZ,
        **{f"reward.{k}": np.asarray(v, dtype=np.float32) for k, v in terms.items()},
        **{f"event.{k}": np.asarray(v, dtype=bool) for k, v in events.items()},
    }
    return arrays, bool(any(successes))


def record_expert_dataset(task: str, dataset: str, episodes: int, seed: int = 0,
                          on_episode: Callable[[int, bool], None] | None = None) -> int:
    """Record `episodes` expert episodes into `dataset`, labelled by their simulated outcome."""
    successes = 0
    for i in range(episodes):
        arrays, success = rollout_expert(task, seed + i)
        successes += success
        with session_scope() as session:
            save_episode(session, dataset=dataset, task=task, arrays=arrays, source="expert", operator="expert",
                         label=EpisodeLabel.success if success else EpisodeLabel.failure, sim_success=success,
                         meta={"seed": seed + i})
        if on_episode:
            on_episode(i, success)
    return successes
