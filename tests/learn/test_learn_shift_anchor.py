"""The shared-shift anchor (``prior_shift_weight``): it weighs the part of the actor's departure from the
frozen BC policy that every state shares, and leaves per-state departures to the MSE anchor."""

import torch
from learn_helpers import random_batch

from worker.learn.cl_sac import CLSAC
from worker.learn.config import config_object, resolve_config


def _agent(**overrides) -> CLSAC:
    cfg = config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "cl_hidden_sizes": [16],
                                                          "cl_dim": 8, **overrides}))
    return CLSAC(cfg, 20, 8, torch.device("cpu"))


def test_shared_shift_is_weighed_and_a_per_state_one_is_not():
    agent = _agent(prior_shift_weight=50.0, prior_reg_weight=0.0)
    obs = torch.randn(64, 20)
    with torch.no_grad():
        prior = agent.prior.deterministic(obs)
    shared = prior.clone()
    shared[:, 2] -= 0.03
    alternating = prior.clone()
    alternating[:, 2] += 0.03 * torch.tensor([1.0, -1.0]).repeat(32)
    assert set(agent._prior_loss(obs, shared)) == {"shift"}
    assert torch.isclose(agent._prior_loss(obs, shared)["shift"], torch.tensor(0.03**2), rtol=1e-3)
    assert agent._prior_loss(obs, alternating)["shift"] < 1e-10


def test_shift_anchor_pulls_a_shared_shift_back_and_is_logged():
    agent = _agent(prior_shift_weight=50.0, prior_reg_weight=0.0, bc_reg_weight=0.0, cl_weight=0.0,
                   policy_delay=1, q_weight_warmup_updates=10**9, actor_lr=1e-3)
    with torch.no_grad():
        agent.actor.net[-1].bias[2] -= 0.3  # every state's elbow increment (pre-tanh) shifted the same way
    obs = torch.randn(256, 20)

    def shared_shift() -> float:
        with torch.no_grad():
            return float((agent.actor.deterministic(obs) - agent.prior.deterministic(obs))[:, 2].mean())

    before = shared_shift()
    batch_metrics = {}
    for _ in range(30):
        batch_metrics = agent.update(random_batch(256), random_batch(64))
    assert before < -0.1
    assert abs(shared_shift()) < 0.5 * abs(before)
    assert "losses/shift_reg_loss" in batch_metrics and "losses/prior_reg_loss" not in batch_metrics


def test_off_by_default_and_the_prior_exists_for_it_alone():
    assert _agent()._prior_loss(torch.randn(4, 20), torch.zeros(4, 8)).keys() == {"prior"}
    alone = _agent(prior_reg_weight=0.0, prior_shift_weight=1.0)
    assert alone.prior is not None
    assert _agent(prior_reg_weight=0.0).prior is None
