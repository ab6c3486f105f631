"""Per-episode action offsets while the critic warms up (warmup_offset_std): what they add and what they leave."""

import numpy as np
import pytest
import torch
from learn_fake_env import FakeGraspEnv
from learn_helpers import BEFORE_ACTOR, policy_actions, train

from worker.learn.config import config_object, resolve_config
from worker.learn.exploration import EpisodeOffset
from worker.learn.loops import Normaliser, OffPolicyTrainer
from worker.sim.env import EPISODE_STEPS


def test_the_offset_is_constant_inside_its_window_and_absent_outside():
    offset = EpisodeOffset(std=0.1, steps=5, horizon=20, act_dim=3, seed=0)
    offset.new_episode()
    action = np.zeros(3, dtype=np.float32)
    shifted = [offset.apply(action, t) for t in range(20)]
    inside = [t for t in range(20) if np.any(shifted[t] != 0)]
    assert inside == list(range(offset.start, offset.start + 5))
    assert all(np.array_equal(shifted[t], shifted[inside[0]]) for t in inside)
    np.testing.assert_allclose(shifted[inside[0]], offset.offset)


def test_a_window_of_zero_steps_covers_the_episode_and_actions_stay_in_the_box():
    offset = EpisodeOffset(std=5.0, steps=0, horizon=20, act_dim=4, seed=1)
    offset.new_episode()
    for t in (0, 19):
        shifted = offset.apply(np.full(4, 0.9, dtype=np.float32), t)
        assert np.all(np.abs(shifted) <= 1.0) and np.any(shifted != 0.9)


def test_each_episode_draws_its_own_offset_and_a_restored_state_draws_the_same_next():
    offset = EpisodeOffset(std=0.1, steps=5, horizon=20, act_dim=3, seed=2)
    offset.new_episode()
    first = offset.offset.copy()
    saved = offset.state_dict()
    offset.new_episode()
    second, second_start = offset.offset.copy(), offset.start
    assert not np.array_equal(first, second)
    restored = EpisodeOffset(std=0.1, steps=5, horizon=20, act_dim=3, seed=99)
    restored.load_state_dict(saved)
    np.testing.assert_array_equal(restored.offset, first)
    restored.new_episode()
    np.testing.assert_array_equal(restored.offset, second)
    assert restored.start == second_start


@pytest.mark.parametrize("algo", ["bc-sac", "cl-sac"])
def test_offsets_change_what_the_critic_learns_from_but_not_the_bc_start(tmp_path, algo):
    plain, plain_hooks = train(algo, tmp_path / "plain", **BEFORE_ACTOR)
    shifted, shifted_hooks = train(algo, tmp_path / "shifted", **BEFORE_ACTOR,
                                   warmup_offset_std=0.5, warmup_offset_steps=10)
    # the offsets have their own RNG: the training stream, hence BC's start, is untouched
    np.testing.assert_array_equal(policy_actions(plain), policy_actions(shifted))

    def critic_losses(hooks):
        return [m["losses/qf_loss"] for _, m in hooks.logs if "losses/qf_loss" in m]

    assert critic_losses(plain_hooks) and critic_losses(plain_hooks) != critic_losses(shifted_hooks)


class _ZeroAgent:
    """Acts 0 everywhere and learns nothing: the replay then holds the offsets alone."""

    needs_expert_batch = False

    def act(self, obs):
        return torch.zeros(obs.shape[0], 8)

    def update(self, batch, expert=None, update_actor=True):
        return {}


def test_offsets_fill_the_replay_until_the_actor_starts_then_stop():
    cfg = config_object(resolve_config("bc-sac", "fast", {"learning_starts": 30, "critic_warmup_updates": 20,
                                                          "critic_burst_updates": 0, "total_env_steps": 120,
                                                          "updates_per_step": 1, "warmup_offset_std": 0.1}))
    offset = EpisodeOffset(0.1, 0, EPISODE_STEPS, 8, seed=0)
    trainer = OffPolicyTrainer("bc-sac", cfg, _ZeroAgent(), FakeGraspEnv(), np.random.default_rng(0), Normaliser(),
                               None, torch.device("cpu"), offset)
    for step in range(120):
        trainer.step(step)
    actions = trainer.replay.actions[:120].numpy()
    actor_start = 30 + 20 - 1  # the 20th critic-only update follows step 48, the actor's first step 49
    assert np.all(np.abs(actions[:actor_start]).max(1) > 0)
    assert np.all(actions[actor_start:] == 0)
