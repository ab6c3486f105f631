"""The demo-return floor on the critic's TD target (`demo_return_floor`)."""

import numpy as np
import pytest
import torch

from worker.learn.buffers import Batch, ReplayBuffer, concat
from worker.learn.config import config_object, resolve_config
from worker.learn.demos import Demonstrations
from worker.learn.loops import Normaliser, demo_buffer
from worker.learn.sac import SAC


def _two_episodes() -> Demonstrations:
    """A terminated 3-step episode (rewards 1, 2, 3) and a 2-step one cut by the time limit (5, 7)."""
    first = {"observation.state": np.arange(60, dtype=np.float32).reshape(3, 20), "action": np.zeros((3, 8)),
             "next.reward": np.array([1.0, 2.0, 3.0]), "next.done": np.array([False, False, True])}
    second = {"observation.state": -np.ones((2, 20), np.float32) * np.arange(1, 3)[:, None],
              "action": np.zeros((2, 8)), "next.reward": np.array([5.0, 7.0]), "next.done": np.array([False, False])}
    return Demonstrations.from_episode_arrays([first, second])


def test_returns_to_go_restart_at_every_episode_end_terminated_or_not():
    g = _two_episodes().returns_to_go(gamma=0.5, reward_scale=0.1)
    expected = [0.1 + 0.5 * 0.2 + 0.25 * 0.3, 0.2 + 0.5 * 0.3, 0.3, 0.5 + 0.5 * 0.7, 0.7]
    np.testing.assert_allclose(g, expected, rtol=1e-6)


def test_demo_buffer_carries_the_floors_and_the_policy_data_none():
    demos = demo_buffer(_two_episodes(), Normaliser(), 0.1, torch.device("cpu"), 0.5)
    online = ReplayBuffer(4, 20, 8)
    online.add(np.zeros(20), np.zeros(8), 1.0, np.zeros(20), False)
    batch = concat(online.take(torch.tensor([0])), demos.take(torch.arange(5)))
    assert torch.isneginf(batch.floors[0])
    np.testing.assert_allclose(batch.floors[1:], _two_episodes().returns_to_go(0.5, 0.1), rtol=1e-6)


def _critic_after(floor: bool, floors: torch.Tensor) -> tuple[torch.Tensor, dict]:
    torch.manual_seed(0)
    cfg = config_object(resolve_config("bc-sac", "fast", {"hidden_sizes": [32], "demo_return_floor": floor}))
    agent = SAC(cfg, 20, 8, torch.device("cpu"))
    obs, actions = torch.randn(32, 20), torch.rand(32, 8) * 2 - 1
    batch = Batch(obs, actions, torch.zeros(32), obs, torch.ones(32), floors)
    for _ in range(300):
        metrics = agent.update(batch, update_actor=False)
    return agent.critic(obs, actions).min(0).values, metrics


@pytest.mark.parametrize("floor", [False, True])
def test_the_floor_lifts_the_critic_to_the_demo_return_only_where_one_is_known(floor: bool):
    floors = torch.full((32,), -torch.inf)
    floors[:16] = 5.0  # demo transitions that earned 5; the rest are the policy's own (reward 0, terminal)
    q, metrics = _critic_after(floor, floors)
    if floor:
        assert q[:16].mean() > 3.0 and metrics["diag/floor_active"] == 1.0
    else:
        assert q[:16].abs().mean() < 1.0 and "diag/floor_active" not in metrics
    assert q[16:].abs().mean() < 2.0
