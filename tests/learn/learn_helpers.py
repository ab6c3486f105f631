import pathlib

import numpy as np
import torch
from learn_fake_env import FakeGraspEnv, expert_episodes

from worker.learn.buffers import Batch
from worker.learn.demos import Demonstrations
from worker.learn.policy import LoadedPolicy
from worker.learn.runner import run_training

TINY = {"hidden_sizes": [32, 32], "batch_size": 32, "eval_episodes": 2, "log_every": 50, "torch_threads": 1}
PER_ALGO = {
    "bc": {"bc_updates": 200, "eval_every": 100, "checkpoint_every": 100},
    "sac": {"learning_starts": 50},
    "bc-sac": {"bc_updates": 50, "critic_warmup_updates": 20, "critic_burst_updates": 100, "learning_starts": 50},
    "cl-sac": {
        "bc_updates": 50,
        "critic_warmup_updates": 20,
        "critic_burst_updates": 100,
        "learning_starts": 50,
        "expert_batch_size": 32,
        "cl_hidden_sizes": [32, 32],
        "cl_dim": 16,
    },
    "awac": {"offline_updates": 50, "learning_starts": 50},
    "ppo": {"n_steps": 64, "n_epochs": 2},
}


SHORT_FINETUNE = {"hidden_sizes": [32, 32], "bc_updates": 50, "learning_starts": 40, "critic_warmup_updates": 20,
                  "critic_burst_updates": 100,
                  "total_env_steps": 160, "eval_every": 0, "checkpoint_every": 0, "expert_batch_size": 32}
"""BC+SAC / CL-SAC in seconds: BC, 20 critic-only updates, then actor updates."""
BEFORE_ACTOR = {**SHORT_FINETUNE, "critic_warmup_updates": 1_000}
"""The same run, but the actor never updates (a warmup of 1,000 > the (160 - 40) x updates_per_step updates)."""


def policy_actions(result) -> np.ndarray:
    """The exported policy's actions on 16 fixed observations."""
    policy = LoadedPolicy.from_bytes(result.policy_bytes, result.policy_config)
    obs = np.random.default_rng(0).normal(size=(16, 20)).astype(np.float32) * 0.1
    return np.array([policy.act(o) for o in obs])


class RecordingHooks:
    def __init__(self, stop_after_checkpoint: int | None = None, stop=lambda: False):
        self.logs: list[tuple[int, dict]] = []
        self.checkpoints: list[int] = []
        self.progress_calls: list[tuple[int, int]] = []
        self.stop_after_checkpoint, self.stop = stop_after_checkpoint, stop
        self.stopped = False

    def log_metrics(self, step, metrics):
        self.logs.append((step, dict(metrics)))

    def progress(self, done_steps, total_steps):
        self.progress_calls.append((done_steps, total_steps))

    def should_stop(self):
        return self.stopped or self.stop()

    def on_checkpoint(self, step, path):
        self.checkpoints.append(step)
        if self.stop_after_checkpoint is not None and step >= self.stop_after_checkpoint:
            self.stopped = True


def demos() -> Demonstrations:
    return Demonstrations.from_episode_arrays(expert_episodes(3))


def train(algo: str, tmp: pathlib.Path, hooks=None, seed: int = 3, **overrides):
    config = {
        **TINY,
        "total_env_steps": 300,
        "eval_every": 150,
        "checkpoint_every": 100,
        **PER_ALGO[algo],
        **overrides,
    }
    if algo == "bc":
        config["total_env_steps"] = 0
    hooks = hooks or RecordingHooks()
    result = run_training(
        algo=algo,
        task="fake",
        config=config,
        seed=seed,
        demos=demos(),
        hooks=hooks,
        checkpoint_dir=tmp,
        device="cpu",
        env_factory=lambda seed: FakeGraspEnv(),
    )
    return result, hooks


def random_batch(n: int = 16) -> Batch:
    """A batch of ``n`` random 20-d / 8-d transitions for agent unit tests."""
    return Batch(
        torch.randn(n, 20), torch.rand(n, 8) * 2 - 1, torch.randn(n), torch.randn(n, 20), torch.zeros(n)
    )
