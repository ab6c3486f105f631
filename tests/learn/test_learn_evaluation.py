import math

import numpy as np
from learn_fake_env import FakeGraspEnv, expert_action

from worker.learn.evaluation import convergence, evaluate, wilson_interval


def test_wilson_interval_known_values():
    low, high = wilson_interval(5, 10)
    assert math.isclose(low, 0.2366, abs_tol=1e-3) and math.isclose(high, 0.7634, abs_tol=1e-3)
    assert wilson_interval(0, 10)[0] == 0.0 and math.isclose(wilson_interval(10, 10)[1], 1.0)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_convergence_needs_three_consecutive_evaluations():
    evals = [
        {"step": s, "wall_s": s / 10, "success_rate": r}
        for s, r in zip([10, 20, 30, 40, 50, 60], [0.9, 0.5, 0.8, 0.85, 0.9, 0.7], strict=True)
    ]
    out = convergence(evals, theta=0.8)
    assert out["converged"] and out["step"] == 30 and out["wall_s"] == 3.0 and out["evaluations"] == 3


def test_convergence_never_reached_is_censored():
    out = convergence([{"step": 1, "wall_s": 1.0, "success_rate": 0.9}] * 2, theta=0.8)
    assert out == {
        "converged": False,
        "censored": True,
        "step": None,
        "wall_s": None,
        "evaluations": None,
        "theta": 0.8,
        "window": 3,
    }


def test_evaluate_counts_events_per_episode_and_is_seeded():
    env = FakeGraspEnv()
    expert = lambda obs: expert_action(obs, env.target)  # noqa: E731
    a = evaluate(expert, lambda seed: FakeGraspEnv(), 5, seed=7)
    b = evaluate(expert, lambda seed: FakeGraspEnv(), 5, seed=7)
    assert a == b and a.n_episodes == 5
    assert a.success_rate == 1.0 and a.collision_rate == 0.0
    idle = evaluate(lambda obs: np.zeros(8, np.float32), lambda seed: FakeGraspEnv(), 3, seed=7)
    assert idle.success_rate == 0.0 and idle.mean_length == 100 and idle.success_ci_high < 1.0
    assert set(a.to_dict()) >= {
        "mean_reward",
        "std_reward",
        "success_rate",
        "success_ci_low",
        "success_ci_high",
        "collision_rate",
        "contact_rate",
    }


class LiftScriptEnv:
    """Episodes of three steps whose object rises as scripted: (lifts per step, success at the end)."""

    def __init__(self, episodes: list[tuple[list[float], bool]]):
        self.episodes, self.current = episodes, 0

    def reset(self, seed=None):
        self.t, self.lifts, self.success = 0, *self.episodes[self.current % len(self.episodes)]
        self.current += 1
        return np.zeros(20, np.float32), {}

    def step(self, action):
        self.t += 1
        done = self.t == len(self.lifts)
        info = {"success": done and self.success, "collision": False, "contact": done and not self.success,
                "lift": self.lifts[self.t - 1]}
        return np.zeros(20, np.float32), 0.0, done and self.success, done and not self.success, info

    def close(self):
        pass


def test_evaluate_counts_grasps_that_lift_the_object_and_lose_it():
    episodes = [([0.0, 0.03, 0.0], False),  # lifted 3 cm, then dropped
                ([0.0, 0.03, 0.07], True),  # a success is not a drop
                ([0.0, 0.01, 0.0], False),  # a 1 cm wobble is not a lift
                ([0.0, 0.0, 0.0], False)]
    out = evaluate(lambda obs: np.zeros(8, np.float32), lambda seed: LiftScriptEnv(episodes), 4, seed=0)
    assert out.success_rate == 0.25 and out.contact_rate == 0.75
    assert out.dropped_rate == 0.25
    assert evaluate(lambda obs: np.zeros(8, np.float32), lambda seed: FakeGraspEnv(), 2, seed=0).dropped_rate == 0.0
