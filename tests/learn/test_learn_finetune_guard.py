"""Guard against the fine-tuning collapse: BC, then a burst of actor updates, must not wreck the BC policy.

On BottleGrasp the collapse showed first as the actor leaving the demonstrations once it started to
update (docs/results.md, method). On the fake task the same failure is visible in seconds: with the
paper's settings (auto-alpha, lr 7.3e-4, raw rewards, no BC anchor) the demo-action MSE jumps ~70x within
~100 actor updates; with the fast preset it stays within a few times its BC value. (The fake task's
returns are no guard: its BC policy never succeeds and its return is dominated by a drift the 3 demos do
not cover, so success is checked on the real tasks by the reproduction instead.)

The second failure was subtler: with the anchors on, the first few hundred actor updates still moved
one action dimension by the same amount on every state (the ball's joint-2 increments by -0.04), which
an MSE barely sees but an episode of joint increments adds up. ``diag/prior_bias`` is that shift; the
fast preset's lambda ramp keeps it at ~0.01 on the fake task, without the ramp it reaches ~0.05.
"""

import pytest
from learn_helpers import train

BURST = {
    "hidden_sizes": [64, 64],
    "bc_updates": 300,
    "learning_starts": 100,
    "critic_warmup_updates": 100,
    "critic_burst_updates": 500,
    "total_env_steps": 600,
    "eval_every": 100,
    "eval_episodes": 5,
    "checkpoint_every": 0,
    "log_every": 50,
}


def _curve(algo: str, tmp_path, preset: str, key: str = "diag/demo_mse", **overrides) -> dict[int, float]:
    _, hooks = train(algo, tmp_path, preset=preset, **{**BURST, **overrides})
    return {step: m[key] for step, m in hooks.logs if key in m}


def _demo_mse(algo: str, tmp_path, preset: str) -> dict[int, float]:
    return _curve(algo, tmp_path, preset)


@pytest.mark.parametrize("algo", ["bc-sac", "cl-sac"])
def test_fast_preset_keeps_the_bc_policy_through_actor_updates(algo, tmp_path):
    mse = _demo_mse(algo, tmp_path, "fast")
    bc_mse = mse[100]  # the actor starts after 100 collection steps and 100 critic-only updates (150-200 steps)
    assert max(mse.values()) <= 5 * bc_mse + 1e-3, mse


def test_guard_detects_the_collapse_of_the_paper_settings(tmp_path):
    """The same burst under the paper preset leaves the demonstrations: the guard above can fail."""
    mse = _demo_mse("bc-sac", tmp_path, "paper")
    assert max(mse.values()) > 20 * mse[100], mse


@pytest.mark.parametrize("algo", ["bc-sac", "cl-sac"])
def test_fast_preset_does_not_shift_an_action_dimension_on_every_state(algo, tmp_path):
    bias = _curve(algo, tmp_path, "fast", "diag/prior_bias")
    assert max(bias.values()) <= 0.025, bias


def test_the_shift_guard_detects_the_unramped_first_updates(tmp_path):
    """Without the lambda ramp the same burst shifts a dimension ~0.05: the guard above can fail."""
    bias = _curve("bc-sac", tmp_path, "fast", "diag/prior_bias", q_weight_warmup_updates=0)
    assert max(bias.values()) > 0.025, bias
