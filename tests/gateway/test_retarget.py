"""Retargeting accuracy on the hand model, and every safety rule between a hand frame and the robot."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from gateway.hand_model import hand_rows
from gateway.recorder import EpisodeRecorder
from gateway.retarget import Retargeter, Safety, ee_to_palm_joint, hand_command
from gateway.robot_session import FreshFrame, RobotSession


@pytest.mark.parametrize(("closure", "opposition"), [(0.0, 0.0), (0.25, 0.8), (0.6, 0.3), (1.0, 1.0)])
def test_analytic_retargeting_inverts_the_hand_model(closure: float, opposition: float) -> None:
    q = np.array([0.3, 0.1, -0.2, 0.9]) / np.linalg.norm([0.3, 0.1, -0.2, 0.9])
    pos, joint_q = ee_to_palm_joint(np.array([0.45, 0.1, 0.2]), q)
    cmd = hand_command(hand_rows(pos, joint_q, closure, opposition))
    assert abs(cmd.closure - closure) < 1e-6 and abs(cmd.opposition - opposition) < 1e-6
    assert np.allclose(cmd.position, [0.45, 0.1, 0.2])


class _FakeRobot:
    def __init__(self) -> None:
        self.targets: list[np.ndarray] = []

    def end_effector_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([0.4, 0.0, 0.3]), np.array([0.0, 0.0, 0.0, 1.0])

    def inverse_kinematics(self, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        self.targets.append(np.asarray(pos))
        return np.zeros(6)


class _FakeEnv:
    def __init__(self) -> None:
        self.robot = _FakeRobot()

    def action_from_targets(self, q: np.ndarray, closure: float, opposition: float) -> np.ndarray:
        return np.concatenate([q, [2 * closure - 1, 2 * opposition - 1]])


def test_workspace_box_and_per_step_delta_clamp() -> None:
    env = _FakeEnv()
    r = Retargeter(env, Safety(alpha=1.0))
    far = hand_command(hand_rows(np.array([5.0, 0.0, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]), 0.0, 0.0))
    for _ in range(40):
        r.action(far)
    steps = np.linalg.norm(np.diff([np.array([0.4, 0.0, 0.3]), *env.robot.targets], axis=0), axis=1)
    assert steps.max() <= Safety().max_step_m + 1e-9
    assert np.isclose(env.robot.targets[-1][0], Safety().workspace_high[0])


def test_low_pass_filter_smooths_a_jump() -> None:
    env = _FakeEnv()
    r = Retargeter(env, Safety(alpha=0.5, max_step_m=1.0))
    r.action(hand_command(hand_rows(np.array([0.5, 0.0, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]), 0.0, 0.0)))
    assert np.allclose(env.robot.targets[-1], [0.45, 0.0, 0.3])


def _session(control: str = "lockstep") -> RobotSession:
    return RobotSession("bottle", 1, control, 1, EpisodeRecorder("t", "bottle"), emit=lambda _m: None)


def _fresh(t_ns: int, flags: int = 15) -> FreshFrame:
    env_pose = (np.array([0.35, 0.0, 0.25]), np.array([0.0, 0.0, 0.0, 1.0]))
    rows = hand_rows(*ee_to_palm_joint(*env_pose), 0.0, 0.0)
    return FreshFrame(rows, np.full(26, flags), t_ns)


@pytest.mark.parametrize(("clutch", "frame_age_s", "flags", "hold"), [
    (False, 0.0, 15, "clutch"), (True, 0.6, 15, "heartbeat"), (True, 0.0, 0, "tracking"), (True, 0.1, 15, None)])
def test_robot_holds_unless_clutched_fresh_and_tracked(clutch: bool, frame_age_s: float, flags: int,
                                                       hold: str | None) -> None:
    async def scenario() -> None:
        s = _session()
        s.set_clutch(clutch)
        now = 10**18
        s.latest = _fresh(now - int(frame_age_s * 1e9), flags)
        states: list[dict] = []
        s.emit = states.append
        await s.step(now_ns=now)
        assert states[0]["hold"] == hold
        if hold:
            assert np.allclose(states[0]["action"][:6], 0.0)
        assert s.recorder.arrays()["event.hold"].tolist() == [hold is not None]
        await s.close()

    asyncio.run(scenario())


def test_stale_frames_are_counted_for_lockstep_but_never_drive() -> None:
    async def scenario() -> None:
        s = _session()
        s.set_clutch(True)
        await s.offer(None)
        assert s.latest is None and s.step_index == 1  # stepped (lock-step), holding: no fresh frame
        await s.close()

    asyncio.run(scenario())
