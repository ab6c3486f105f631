"""Critic-side options measured on the mid-run dip (docs/results.md, D17): burst, ensemble, collisions."""

import numpy as np
import pytest
import torch
from learn_fake_env import FakeGraspEnv
from learn_helpers import SHORT_FINETUNE, demos

from worker.learn.config import config_object, resolve_config
from worker.learn.loops import Normaliser
from worker.learn.runner import _build


def _trainer(algo: str, env_factory=lambda seed: FakeGraspEnv(), **overrides):
    cfg = config_object(resolve_config(algo, "fast", {**SHORT_FINETUNE, **overrides}))
    torch.manual_seed(0)
    return _build(algo, cfg, env_factory, 0, np.random.default_rng(0), Normaliser(), demos(), torch.device("cpu"),
                  lambda: False)


def test_the_critic_burst_runs_before_the_first_actor_update_and_leaves_the_actor_as_it_was():
    trainer = _trainer("bc-sac", critic_burst_updates=50, updates_per_step=1, policy_delay=2)  # its own cadence
    trainer.pretrain(lambda: False)
    agent, cfg = trainer.agent, trainer.cfg
    step = 0
    while trainer.warmup_left:
        before = [p.detach().clone() for p in agent.actor.parameters()]
        trainer.step(step)
        step += 1
    assert agent.critic_updates == cfg.critic_warmup_updates + 50  # the burst came with the last warm-up update
    assert agent.actor_updates == 0
    assert all(torch.equal(a, b) for a, b in zip(before, agent.actor.parameters(), strict=True))
    trainer.step(step)
    trainer.step(step + 1)
    assert agent.actor_updates == 1 and agent.critic_updates == cfg.critic_warmup_updates + 52  # no second burst


def test_an_ensemble_of_critics_is_built_and_trained_as_one():
    trainer = _trainer("bc-sac", num_critics=5)
    trainer.pretrain(lambda: False)
    for step in range(trainer.cfg.learning_starts + 5):
        trainer.step(step)
    obs = torch.zeros(7, 20)
    assert trainer.agent.critic(obs, torch.zeros(7, 8)).shape == (5, 7)


def test_training_episodes_can_run_on_through_collisions_while_evaluations_still_end_there():
    import worker.sim

    made = []

    def factory(seed):
        made.append(worker.sim.make_env("bottle"))
        return made[-1]

    trainer = _trainer("bc-sac", env_factory=factory, collisions_end_training_episodes=False)
    assert trainer.stepper.env.unwrapped.terminate_on_collision is False
    assert factory(0).unwrapped.terminate_on_collision is True  # an evaluation env
    for env in made:
        env.close()
    with pytest.raises(ValueError, match="terminate_on_collision"):
        _trainer("bc-sac", collisions_end_training_episodes=False)
