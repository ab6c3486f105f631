import gymnasium as gym
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from worker.sim import ENV_IDS


def test_gymnasium_and_sb3_checkers_pass(task):
    env = gym.make(ENV_IDS[task])
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
    env.close()
