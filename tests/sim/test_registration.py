import gymnasium as gym
import pytest

import worker.sim


def test_import_registers_the_three_ids():
    assert worker.sim.TASKS == ("bottle", "ball", "drill")
    for env_id in ("dexlab/BottleGrasp-v0", "dexlab/BallGrasp-v0", "dexlab/DrillGrasp-v0"):
        assert env_id in gym.registry


def test_gym_make_builds_the_env():
    env = gym.make("dexlab/BottleGrasp-v0")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (20,) and env.action_space.shape == (8,)
    env.close()


def test_unknown_task_lists_the_valid_ones():
    with pytest.raises(ValueError, match="Available: bottle, ball, drill"):
        worker.sim.make_env("cup")


def test_unknown_option_lists_the_valid_ones():
    with pytest.raises(ValueError, match="Unknown option.*noise_std"):
        worker.sim.make_env("bottle", nosie_std=0.1)


def test_unknown_ball_mode_and_reward_parameter_are_rejected():
    with pytest.raises(ValueError, match="Available: compliant, fem, spring"):
        worker.sim.make_env("ball", task_options={"mode": "jelly"})
    with pytest.raises(ValueError, match="Available:.*z1"):
        worker.sim.make_env("bottle", reward={"zeta": 1.0})
