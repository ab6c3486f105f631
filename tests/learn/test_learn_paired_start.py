"""CL-SAC and BC+SAC of one seed start their actor updates from the same BC policy (a paired ablation)."""

import numpy as np
from learn_helpers import BEFORE_ACTOR, policy_actions, train


def test_the_projection_head_does_not_change_the_bc_start(tmp_path):
    contrastive, _ = train("cl-sac", tmp_path / "cl", **BEFORE_ACTOR)
    plain, _ = train("bc-sac", tmp_path / "plain", **BEFORE_ACTOR)
    np.testing.assert_array_equal(policy_actions(contrastive), policy_actions(plain))


def test_another_seed_gives_another_bc_start(tmp_path):
    """The check above can fail: BC's start does depend on the training stream it draws from."""
    first, _ = train("bc-sac", tmp_path / "a", **BEFORE_ACTOR)
    other, _ = train("bc-sac", tmp_path / "b", **{**BEFORE_ACTOR, "bc_updates": 51})
    assert np.abs(policy_actions(first) - policy_actions(other)).max() > 0
