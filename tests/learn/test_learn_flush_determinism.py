"""A seed fixes a run: how often metrics are flushed (every N steps, or every few seconds) changes nothing."""

import numpy as np
import pytest
from learn_helpers import policy_actions, train

SHORT = {"hidden_sizes": [32, 32], "bc_updates": 50, "learning_starts": 40, "critic_warmup_updates": 20,
         "critic_burst_updates": 100,
         "total_env_steps": 160, "eval_every": 0, "checkpoint_every": 0}


@pytest.mark.parametrize("algo", ["cl-sac", "bc-sac"])
def test_the_policy_does_not_depend_on_how_often_the_diagnostics_ran(algo, tmp_path):
    rare, _ = train(algo, tmp_path / "rare", **SHORT, log_every=1_000, log_interval_s=1e9)
    often, hooks = train(algo, tmp_path / "often", **SHORT, log_every=3, log_interval_s=1e9)
    assert sum("diag/prior_bias" in m for _, m in hooks.logs) > 20  # the diagnostics did run, often
    np.testing.assert_array_equal(policy_actions(rare), policy_actions(often))  # bit for bit, not merely close
