import numpy as np
import pytest

from worker.sim.env import EPISODE_STEPS
from worker.sim.tasks.base import RESET_CLEARANCE


def _rollout(env, seed: int, steps: int = 30) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, 8).astype(np.float32))
        out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("task_name", ["bottle", "ball"])
def test_same_seed_same_trajectory_even_after_other_episodes(make, task_name):
    a, b = make(task_name), make(task_name)
    first = _rollout(a, seed=7)
    _rollout(b, seed=3)
    np.testing.assert_array_equal(first, _rollout(b, seed=7))
    assert not np.array_equal(first, _rollout(a, seed=8))


def test_resets_randomise_the_object_inside_the_region(make):
    env = make("drill")
    region = env.unwrapped.task.region
    poses = []
    for seed in range(5):
        env.reset(seed=seed)
        pos, quat = env.unwrapped.object_pose()
        assert region.x[0] <= pos[0] <= region.x[1] and region.y[0] <= pos[1] <= region.y[1]
        poses.append(np.concatenate([pos, quat]))
    assert np.unique(np.round(poses, 4), axis=0).shape[0] == 5


@pytest.mark.parametrize("task_name", ["bottle", "drill"])
def test_resets_redraw_placements_under_the_home_hand_and_keep_clear_first_draws(make, task_name):
    env = make(task_name)
    u = env.unwrapped
    redrawn = kept = 0
    for seed in range(1_000_042, 1_000_092):  # seed 42's final-evaluation placements: 8 of them touched
        env.reset(seed=seed)
        assert u.task.gap_to(u.robot.body, RESET_CLEARANCE) >= RESET_CLEARANCE
        first_draw, _ = u.task.sample_pose(np.random.Generator(np.random.PCG64(seed)))
        if np.allclose(u.object_pose()[0][:2], first_draw[:2], atol=1e-3):
            kept += 1
        else:
            redrawn += 1
    assert 3 <= redrawn <= 15 and kept == 50 - redrawn


def test_info_carries_every_term_and_event(make):
    env = make("bottle")
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.zeros(8, dtype=np.float32))
    for key in ("reward/dist", "reward/smooth", "reward/succ", "reward/pose"):
        assert isinstance(info[key], float)
    assert reward == pytest.approx(info["reward/total"])
    assert reward == pytest.approx(sum(info[k] for k in ("reward/dist", "reward/smooth", "reward/succ", "reward/pose")))
    for key in ("success", "collision", "contact", "is_success"):
        assert isinstance(info[key], bool)


def test_episode_truncates_at_t(make):
    env = make("bottle")
    env.reset(seed=0)
    ends = [env.step(np.zeros(8, dtype=np.float32))[2:4] for _ in range(EPISODE_STEPS)]
    assert ends[-1] == (False, True)
    assert not any(terminated or truncated for terminated, truncated in ends[:-1])


@pytest.mark.parametrize("bad", [np.zeros(7), np.zeros((2, 8)), np.r_[np.zeros(7), np.nan], np.r_[np.zeros(7), np.inf]])
def test_bad_actions_raise(make, bad):
    env = make("bottle")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="Action must"):
        env.step(bad)


def test_render_rgb_array_headless(make):
    env = make("bottle", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 10


def test_action_from_targets_is_normalised_and_clipped(make):
    env = make("bottle").unwrapped
    env.reset(seed=0)
    q = env.robot.arm_joint_positions()
    a = env.action_from_targets(q + np.array([0.03, -1.0, 0, 0, 0, 0]), closure=1.0, opposition=0.0)
    np.testing.assert_allclose(a, [0.5, -1, 0, 0, 0, 0, 1, -1], atol=1e-5)



def _episode(env, obs, policy) -> tuple[int, dict]:
    """Steps taken and the last info of the episode that starts at ``obs``, under ``policy(obs)``."""
    done, steps = False, 0
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done, steps = terminated or truncated, steps + 1
    return steps, info


def test_an_event_that_ends_the_episode_is_charged_as_held_for_a_fixed_count_of_steps(make):
    """Revision 4 (docs/sim.md): the object stays lifted, the stopped arm in its collision, for 50 steps
    whatever step the event came at; revision 3 charged the steps the episode had left."""
    from worker.sim.expert import ScriptedExpert

    env = make("bottle")
    expert = ScriptedExpert(env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    steps, info = _episode(env, obs, expert.act)
    assert info["success"] and steps < EPISODE_STEPS
    assert info["reward/succ"] == pytest.approx(1000 * 50)
    dive = np.array([0, 1, 1, 0, 0, 0, 0, 0], dtype=np.float32)  # shoulder and elbow down into the table
    dive_steps, info = _episode(env, env.reset(seed=0)[0], lambda _: dive)
    assert info["collision"] and dive_steps < EPISODE_STEPS and dive_steps != steps
    assert info["reward/succ"] == pytest.approx(-100 * 50)
    left = make("bottle", reward={"held_steps": None})  # revision 3: the steps the episode had left
    obs, _ = left.reset(seed=0)
    expert = ScriptedExpert(left)
    expert.reset()
    assert _episode(left, obs, expert.act)[1]["reward/succ"] == pytest.approx(1000 * (EPISODE_STEPS - steps + 1))
    assert _episode(left, left.reset(seed=0)[0], lambda _: dive)[1]["reward/succ"] == pytest.approx(
        -100 * (EPISODE_STEPS - dive_steps + 1))
    going_on = make("bottle", terminate_on_collision=False)  # a collision that does not end it: once per step
    obs, _ = going_on.reset(seed=0)
    charged = [going_on.step(dive)[4]["reward/succ"] for _ in range(EPISODE_STEPS)]
    assert -100.0 in charged and min(charged) == -100.0
    once = make("bottle", reward={"hold_terminal_events": False})  # revision 2's reading
    steps, info = _episode(once, once.reset(seed=0)[0], lambda _: dive)
    assert info["collision"] and info["reward/succ"] == -100.0


def test_a_hold_of_no_steps_is_refused(make):
    with pytest.raises(ValueError, match="held_steps must be a positive"):
        make("bottle", reward={"held_steps": 0})
