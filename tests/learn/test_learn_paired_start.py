"""CL-SAC and BC+SAC of one seed start their actor updates from the same BC policy (a paired ablation)."""

import numpy as np
from learn_helpers import train

from worker.learn.policy import LoadedPolicy

# the actor never updates: BC, then 120 critic-only updates (warmup 200 > the 160 - 40 steps that update)
BEFORE_ACTOR = {"hidden_sizes": [32, 32], "bc_updates": 50, "learning_starts": 40, "critic_warmup_updates": 200,
                "total_env_steps": 160, "eval_every": 0, "checkpoint_every": 0, "expert_batch_size": 32}


def _actions(result) -> np.ndarray:
    policy = LoadedPolicy.from_bytes(result.policy_bytes, result.policy_config)
    obs = np.random.default_rng(0).normal(size=(16, 20)).astype(np.float32) * 0.1
    return np.array([policy.act(o) for o in obs])


def test_the_projection_head_does_not_change_the_bc_start(tmp_path):
    contrastive, _ = train("cl-sac", tmp_path / "cl", **BEFORE_ACTOR)
    plain, _ = train("bc-sac", tmp_path / "plain", **BEFORE_ACTOR)
    np.testing.assert_array_equal(_actions(contrastive), _actions(plain))


def test_another_seed_gives_another_bc_start(tmp_path):
    """The check above can fail: BC's start does depend on the training stream it draws from."""
    first, _ = train("bc-sac", tmp_path / "a", **BEFORE_ACTOR)
    other, _ = train("bc-sac", tmp_path / "b", **{**BEFORE_ACTOR, "bc_updates": 51})
    assert np.abs(_actions(first) - _actions(other)).max() > 0
