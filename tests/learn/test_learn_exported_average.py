"""export_ema_tau: the evaluated and exported policy is a running average of the actor, starting at BC."""

import numpy as np
import pytest
from learn_helpers import train

from worker.learn.policy import LoadedPolicy

SHORT = {"hidden_sizes": [32, 32], "bc_updates": 50, "learning_starts": 40, "critic_warmup_updates": 20,
         "total_env_steps": 160, "eval_every": 0, "checkpoint_every": 0, "expert_batch_size": 32}
NO_ACTOR_UPDATES = {**SHORT, "critic_warmup_updates": 200}


def _actions(result) -> np.ndarray:
    policy = LoadedPolicy.from_bytes(result.policy_bytes, result.policy_config)
    obs = np.random.default_rng(0).normal(size=(16, 20)).astype(np.float32) * 0.1
    return np.array([policy.act(o) for o in obs])


@pytest.mark.parametrize("algo", ["bc-sac", "cl-sac"])
def test_the_average_starts_at_the_bc_policy_and_follows_the_actor(algo, tmp_path):
    bc_start = _actions(train(algo, tmp_path / "bc", **NO_ACTOR_UPDATES)[0])
    actor = _actions(train(algo, tmp_path / "actor", **SHORT, export_ema_tau=0.0)[0])
    frozen = _actions(train(algo, tmp_path / "frozen", **SHORT, export_ema_tau=1e-12)[0])
    latest = _actions(train(algo, tmp_path / "latest", **SHORT, export_ema_tau=1.0)[0])
    halfway = _actions(train(algo, tmp_path / "halfway", **SHORT, export_ema_tau=0.05)[0])
    assert np.abs(actor - bc_start).max() > 1e-4  # the actor did move during the run
    np.testing.assert_allclose(frozen, bc_start, atol=1e-6)  # a tiny tau leaves the average at BC
    np.testing.assert_array_equal(latest, actor)  # tau = 1 is the actor itself, and training is unchanged
    assert 0 < np.abs(halfway - bc_start).max() and np.abs(halfway - actor).max() > 0


def test_export_ema_tau_must_be_a_fraction():
    from worker.learn.config import resolve_config

    with pytest.raises(ValueError, match="export_ema_tau"):
        resolve_config("cl-sac", "fast", {"export_ema_tau": 1.5})
