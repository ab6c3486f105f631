import numpy as np
import pytest
import torch

from worker.learn.bc import BC
from worker.learn.demos import Demonstrations
from worker.learn.loops import Normaliser, demo_buffer


def _episode(t, done):
    return {
        "observation.state": np.arange(t * 20, dtype=np.float32).reshape(t, 20),
        "action": np.zeros((t, 8), np.float32),
        "next.reward": np.ones(t, np.float32),
        "next.done": np.array([False] * (t - 1) + [done]),
    }


def test_from_episode_arrays_builds_next_obs_and_terminals():
    d = Demonstrations.from_episode_arrays([_episode(3, True), _episode(2, False)])
    assert len(d) == 5 and d.n_episodes == 2
    np.testing.assert_array_equal(d.next_obs[0], d.obs[1])
    np.testing.assert_array_equal(d.next_obs[2], d.obs[2])  # last step: the state itself
    assert d.terminals.tolist() == [False, False, True, False, False]


def test_from_episode_arrays_rejects_bad_shapes():
    bad = _episode(3, True)
    bad["action"] = np.zeros((3, 7), np.float32)
    with pytest.raises(ValueError, match="inconsistent shapes"):
        Demonstrations.from_episode_arrays([bad])


def test_bc_reduces_mse_on_toy_dataset():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(256, 20)).astype(np.float32)
    actions = np.tanh(obs[:, :8] * 0.7).astype(np.float32)
    demos = Demonstrations(obs, actions, np.zeros(256, np.float32), obs, np.zeros(256, bool), 1)
    buf = demo_buffer(demos, Normaliser(), 1.0, torch.device("cpu"), 0.98)
    from worker.learn.nets import SquashedGaussianActor

    bc = BC(SquashedGaussianActor(20, 8, (64, 64)), lr=3e-3)
    first = float(bc.update(buf, 64)["losses/bc_loss"])
    for _ in range(300):
        last = float(bc.update(buf, 64)["losses/bc_loss"])
    assert last < 0.2 * first


def test_the_digest_tells_recordings_apart():
    episodes = [_episode(5, True), _episode(3, False)]
    same = Demonstrations.from_episode_arrays(episodes).digest()
    assert same == Demonstrations.from_episode_arrays([dict(e) for e in episodes]).digest() and len(same) == 16
    moved = [dict(e) for e in episodes]
    moved[0]["action"] = moved[0]["action"] + 1e-6
    assert Demonstrations.from_episode_arrays(moved).digest() != same
