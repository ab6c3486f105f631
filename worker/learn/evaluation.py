"""Deterministic evaluation over seeded episodes, Wilson intervals and time-to-threshold (numpy only)."""

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

EVAL_SEED_OFFSET = 1_000_000
"""A run with seed s evaluates on reset seeds s + EVAL_SEED_OFFSET, +1, ...: demonstrations must be recorded
below this offset, or the evaluation replays the demonstrated placements."""
DROPPED_LIFT = 0.02
"""m: an episode that ends without success after the object rose this far (``info["lift"]``) dropped it:
the grasp closed on the object but did not hold (a third of the tasks' 6 cm success lift)."""


@dataclass
class EvalSummary:
    n_episodes: int
    mean_reward: float
    std_reward: float
    success_rate: float
    success_ci_low: float
    success_ci_high: float
    collision_rate: float
    contact_rate: float
    mean_length: float
    dropped_rate: float = 0.0
    """Share of episodes that lifted the object at least DROPPED_LIFT and still ended without success."""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval for k successes out of n (n = 0 gives (0, 1))."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def evaluate(
    policy_act: Callable[[np.ndarray], np.ndarray],
    env_factory,
    n_episodes: int,
    seed: int,
    should_stop: Callable[[], bool] = lambda: False,
) -> EvalSummary:
    """Run ``n_episodes`` episodes with reset seeds seed, seed+1, ...; an event counts once per episode.

    Success, collision and contact are read from ``info["success"]`` (or ``is_success``),
    ``info["collision"]`` and ``info["contact"]`` at every step, the object's rise from ``info["lift"]``
    (0 where the env has none). Stops early (summarising the episodes done so far) when ``should_stop()``
    turns True.
    """
    env = env_factory(seed)
    returns, lengths, success, collision, contact, dropped = [], [], [], [], [], []
    try:
        for i in range(n_episodes):
            if should_stop():
                break
            obs, _ = env.reset(seed=seed + i)
            total, steps, flags, highest = 0.0, 0, [False, False, False], 0.0
            done = False
            while not done:
                obs, reward, terminated, truncated, info = env.step(policy_act(obs))
                total += float(reward)
                steps += 1
                flags[0] |= bool(info.get("success", info.get("is_success", False)))
                flags[1] |= bool(info.get("collision", False))
                flags[2] |= bool(info.get("contact", False))
                highest = max(highest, float(info.get("lift", 0.0)))
                done = terminated or truncated
            returns.append(total)
            lengths.append(steps)
            success.append(flags[0])
            collision.append(flags[1])
            contact.append(flags[2])
            dropped.append(highest >= DROPPED_LIFT and not flags[0])
    finally:
        env.close()
    n = len(returns)
    k = int(sum(success))
    low, high = wilson_interval(k, n)
    return EvalSummary(
        n_episodes=n,
        mean_reward=_mean(returns),
        std_reward=float(np.std(returns)) if n else math.nan,
        success_rate=_mean(success),
        success_ci_low=low,
        success_ci_high=high,
        collision_rate=_mean(collision),
        contact_rate=_mean(contact),
        mean_length=_mean(lengths),
        dropped_rate=_mean(dropped),
    )


def _mean(values: list) -> float:
    return float(np.mean(values)) if values else math.nan


def convergence(evals: list[dict], theta: float, window: int = 3) -> dict:
    """First evaluation where success >= theta and stays so for ``window`` consecutive evaluations.

    ``evals`` are records with ``step``, ``wall_s`` and ``success_rate`` in evaluation order. Returns
    ``{"converged", "censored", "step", "wall_s", "evaluations", "theta", "window"}``; a run that never
    converges is censored, with step, wall_s and evaluations None.
    """
    rates = [e["success_rate"] for e in evals]
    for i in range(len(rates) - window + 1):
        if all(r >= theta for r in rates[i : i + window]):
            return {
                "converged": True,
                "censored": False,
                "step": evals[i]["step"],
                "wall_s": evals[i]["wall_s"],
                "evaluations": i + 1,
                "theta": theta,
                "window": window,
            }
    return {
        "converged": False,
        "censored": True,
        "step": None,
        "wall_s": None,
        "evaluations": None,
        "theta": theta,
        "window": window,
    }
