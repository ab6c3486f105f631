"""A tiny, fast stand-in for the dexlab grasp envs: same spaces, info keys and episode length."""

import gymnasium as gym
import numpy as np


class FakeGraspEnv(gym.Env):
    """Move a 20-d state towards a fixed target: actions 0..7 push dims 0..7; success near the target."""

    metadata: dict = {"render_modes": []}

    def __init__(self, max_steps: int = 100):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (20,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (8,), np.float32)
        self.max_steps = max_steps
        self.target = np.linspace(-0.5, 0.5, 8).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.state = np.zeros(20, np.float32)
        self.state[:8] = self.np_random.uniform(-1, 1, 8)
        return self.state.copy(), {}

    def step(self, action):
        action = np.clip(np.asarray(action, np.float32), -1, 1)
        before = float(np.sum((self.state[:8] - self.target) ** 2))
        self.state[:8] += 0.1 * action
        self.state[8:16] = action
        self.t += 1
        dist = float(np.sum((self.state[:8] - self.target) ** 2))
        success = dist < 0.05
        collision = bool(np.abs(self.state[:8]).max() > 2.0)
        contact = dist < 0.2 and not success
        terms = {
            "reward/dist": -dist,
            "reward/smooth": before - dist,
            "reward/succ": 10.0 * success,
            "reward/pose": 0.0,
        }
        reward = sum(terms.values())
        info = {
            **terms,
            "success": success,
            "is_success": success,
            "collision": collision,
            "contact": contact,
        }
        return self.state.copy(), float(reward), bool(success), self.t >= self.max_steps, info


def expert_action(obs: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.clip((target - obs[:8]) * 5.0, -1, 1).astype(np.float32)


def expert_episodes(n: int = 3, seed: int = 0) -> list[dict[str, np.ndarray]]:
    env = FakeGraspEnv()
    out = []
    for i in range(n):
        obs, _ = env.reset(seed=seed + i)
        states, actions, rewards, dones = [], [], [], []
        done = False
        while not done:
            a = expert_action(obs, env.target)
            states.append(obs)
            actions.append(a)
            obs, r, term, trunc, _ = env.step(a)
            done = term or trunc
            rewards.append(r)
            dones.append(done)
        out.append(
            {
                "observation.state": np.array(states, np.float32),
                "action": np.array(actions, np.float32),
                "next.reward": np.array(rewards, np.float32),
                "next.done": np.array(dones, bool),
            }
        )
    return out
