import numpy as np

from worker.sim.expert import ScriptedExpert, WristTarget


def test_expert_solves_each_task(make, task):
    env = make(task)
    expert = ScriptedExpert(env)
    wins = 0
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        expert.reset()
        for _ in range(100):
            target = expert.wrist_target()
            assert isinstance(target, WristTarget) and target.quaternion_xyzw.shape == (4,)
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            if terminated or truncated:
                break
        wins += info["success"]
        if info["success"]:
            assert info["lift"] >= env.unwrapped.lift_height
    assert wins >= 4


def test_streaming_the_wrist_targets_reproduces_the_expert(make):
    """A teleop client that only sees WristTarget and uses the robot's IK drives the same episode."""
    a, b = make("bottle"), make("bottle")
    ea, eb = ScriptedExpert(a), ScriptedExpert(b)
    a.reset(seed=5), b.reset(seed=5)
    ea.reset(), eb.reset()
    for _ in range(40):
        t = eb.wrist_target()
        eb.t += 1
        q = b.unwrapped.robot.inverse_kinematics(t.position, t.quaternion_xyzw, iterations=2)
        obs_b, *_ = b.step(b.unwrapped.action_from_targets(q, t.closure, t.opposition))
        obs_a, *_ = a.step(ea.act(None))
    np.testing.assert_array_equal(obs_a, obs_b)
