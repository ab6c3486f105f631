import numpy as np

from worker.sim.assets import BALL_MESH, ROBOT_URDF
from worker.sim.assets.build_assets import ball_mesh, robot_urdf
from worker.sim.robot import COUPLINGS


def test_committed_assets_match_the_generator():
    assert ROBOT_URDF.read_text() == robot_urdf()
    assert BALL_MESH.read_text() == ball_mesh()


def test_distal_joints_follow_their_actuator(make):
    env = make("bottle").unwrapped
    env.reset(seed=0)
    q = env.robot.arm_joint_positions()
    for _ in range(20):
        env.step(env.action_from_targets(q, closure=0.6, opposition=1.0))
    r, c = env.robot, env.client
    for follower, driver, ratio in COUPLINGS:
        qf = c.getJointState(r.body, r.index[follower])[0]
        qd = c.getJointState(r.body, r.index[driver])[0]
        assert abs(qf - ratio * qd) < 0.02, follower
    np.testing.assert_allclose(env.hand_state() / r.hand_upper, [1, 0.6, 0.6, 0.6, 0.6, 0.6], atol=0.05)


def test_inverse_kinematics_reaches_the_grasp_pose(make):
    env = make("bottle").unwrapped
    env.reset(seed=1)
    pos, quat = env.grasp_pose()
    q = env.robot.inverse_kinematics(pos, quat, iterations=4)
    for j, v in zip(env.robot.arm, q, strict=True):
        env.client.resetJointState(env.robot.body, j, v)
    got_pos, got_quat = env.robot.end_effector_pose()
    np.testing.assert_allclose(got_pos, pos, atol=2e-3)
    assert abs(np.dot(got_quat, quat)) > 0.999
