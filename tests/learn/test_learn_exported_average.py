"""export_ema_tau: the evaluated and exported policy is a running average of the actor, starting at BC."""

import numpy as np
import pytest
from learn_helpers import BEFORE_ACTOR, SHORT_FINETUNE, policy_actions, train


@pytest.mark.parametrize("algo", ["bc-sac", "cl-sac"])
def test_the_average_starts_at_the_bc_policy_and_follows_the_actor(algo, tmp_path):
    bc_start = policy_actions(train(algo, tmp_path / "bc", **BEFORE_ACTOR)[0])
    actor = policy_actions(train(algo, tmp_path / "actor", **SHORT_FINETUNE, export_ema_tau=0.0)[0])
    frozen = policy_actions(train(algo, tmp_path / "frozen", **SHORT_FINETUNE, export_ema_tau=1e-12)[0])
    latest = policy_actions(train(algo, tmp_path / "latest", **SHORT_FINETUNE, export_ema_tau=1.0)[0])
    halfway = policy_actions(train(algo, tmp_path / "halfway", **SHORT_FINETUNE, export_ema_tau=0.05)[0])
    assert np.abs(actor - bc_start).max() > 1e-4  # the actor did move during the run
    np.testing.assert_allclose(frozen, bc_start, atol=1e-6)  # a tiny tau leaves the average at BC
    np.testing.assert_array_equal(latest, actor)  # tau = 1 is the actor itself, and training is unchanged
    assert 0 < np.abs(halfway - bc_start).max() and np.abs(halfway - actor).max() > 0


def test_export_ema_tau_must_be_a_fraction():
    from worker.learn.config import resolve_config

    with pytest.raises(ValueError, match="export_ema_tau"):
        resolve_config("cl-sac", "fast", {"export_ema_tau": 1.5})


def test_awac_exports_the_average_from_its_bc_start_too(tmp_path):
    run = {"bc_updates": 50, "offline_updates": 50, "total_env_steps": 120, "eval_every": 0, "checkpoint_every": 0}
    bc_start = policy_actions(train("awac", tmp_path / "bc", **{**run, "offline_updates": 0, "total_env_steps": 40})[0])
    actor = policy_actions(train("awac", tmp_path / "actor", **run, export_ema_tau=0.0)[0])
    frozen = policy_actions(train("awac", tmp_path / "frozen", **run, export_ema_tau=1e-12)[0])
    latest = policy_actions(train("awac", tmp_path / "latest", **run, export_ema_tau=1.0)[0])
    assert np.abs(actor - bc_start).max() > 1e-4
    np.testing.assert_allclose(frozen, bc_start, atol=1e-6)
    np.testing.assert_array_equal(latest, actor)
