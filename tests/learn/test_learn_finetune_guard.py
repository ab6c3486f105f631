"""Guard against the fine-tuning collapse: BC, then a burst of actor updates, must not wreck the BC policy.

On BottleGrasp the collapse showed first as the actor leaving the demonstrations once it started to
update (docs/results.md, method). On the fake task the same failure is visible in seconds: with the
paper's settings (auto-alpha, lr 7.3e-4, raw rewards, no BC anchor) the demo-action MSE jumps ~70x within
~100 actor updates; with the fast preset it stays within a few times its BC value. (The fake task's
returns are no guard: its BC policy never succeeds and its return is dominated by a drift the 3 demos do
not cover, so success is checked on the real tasks by the reproduction instead.)
"""

import pytest
from learn_helpers import train

BURST = {
    "hidden_sizes": [64, 64],
    "bc_updates": 300,
    "learning_starts": 100,
    "critic_warmup_updates": 100,
    "total_env_steps": 600,
    "eval_every": 100,
    "eval_episodes": 5,
    "checkpoint_every": 0,
    "log_every": 50,
}


def _demo_mse(algo: str, tmp_path, preset: str) -> dict[int, float]:
    _, hooks = train(algo, tmp_path, preset=preset, **BURST)
    return {step: m["diag/demo_mse"] for step, m in hooks.logs if "diag/demo_mse" in m}


@pytest.mark.parametrize("algo", ["bc-sac", "cl-sac"])
def test_fast_preset_keeps_the_bc_policy_through_actor_updates(algo, tmp_path):
    mse = _demo_mse(algo, tmp_path, "fast")
    bc_mse = mse[100]  # the actor starts updating after step 200 (100 collection + 100 critic-only updates)
    assert max(mse.values()) <= 5 * bc_mse + 1e-3, mse


def test_guard_detects_the_collapse_of_the_paper_settings(tmp_path):
    """The same burst under the paper preset leaves the demonstrations: the guard above can fail."""
    mse = _demo_mse("bc-sac", tmp_path, "paper")
    assert max(mse.values()) > 20 * mse[100], mse
