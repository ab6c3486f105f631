"""Scripted expert: approach, pre-grasp, grasp, lift, planned as wrist targets and tracked through IK."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

PRE_GRASP_OFFSET = 0.12  # m back along the palm normal: the opposing thumb (0.107 m long) swings clear
APPROACH_CLEARANCE = 0.03  # m above the pre-grasp at the end of the fast approach; lowered while opposing
LIFT = 0.12  # m the wrist rises after closing
# Phase lengths in control steps: approach, pre-grasp (descend, thumb opposes), move in, close, lift.
PHASES = (30, 8, 16, 12, 22)


@dataclass(frozen=True)
class WristTarget:
    """Target palm pose in the robot base frame (REP-103) and hand-pose commands in [0, 1]."""

    position: np.ndarray
    quaternion_xyzw: np.ndarray
    closure: float
    opposition: float


def _smooth(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


def _slerp(q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + u * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - u) * th) * q0 + np.sin(u * th) * q1) / np.sin(th)


class ScriptedExpert:
    """Solves the grasp tasks from privileged state (the true object pose)."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env.unwrapped
        self.reset()

    def reset(self) -> None:
        """Call after ``env.reset``: plans from the current palm pose."""
        self.t = 0
        self._start = self.env.robot.end_effector_pose()

    def wrist_target(self) -> WristTarget:
        """The target for the current step; the grasp follows the object until the hand closes."""
        grasp_pos, quat = self.env.grasp_pose() if self.t < sum(PHASES[:3]) else self._grasp
        if self.t < sum(PHASES[:3]):
            self._grasp = (grasp_pos, quat)
        normal = self.env.robot.palm_normal(quat)
        pre = grasp_pos - PRE_GRASP_OFFSET * normal
        t, (a, p, m, c, _lift) = self.t, PHASES
        start_pos, start_quat = self._start
        above = pre + np.array([0.0, 0.0, APPROACH_CLEARANCE])
        if t < a:
            u = _smooth((t + 1) / a)
            return WristTarget(start_pos + u * (above - start_pos), _slerp(start_quat, quat, u), 0.0, 0.0)
        if t < a + p:
            u = _smooth((t - a + 1) / p)
            return WristTarget(above + u * (pre - above), quat, 0.0, u)
        if t < a + p + m:
            u = _smooth((t - a - p + 1) / m)
            return WristTarget(pre + u * (grasp_pos - pre), quat, 0.0, 1.0)
        if t < a + p + m + c:
            return WristTarget(grasp_pos, quat, _smooth((t - a - p - m + 1) / c), 1.0)
        u = _smooth((t - a - p - m - c + 1) / _lift)
        return WristTarget(grasp_pos + np.array([0.0, 0.0, u * LIFT]), quat, 1.0, 1.0)

    def advance(self) -> None:
        """Move on to the next step's target (for a client that streams `wrist_target()` itself)."""
        self.t += 1

    def act(self, obs: np.ndarray | None = None) -> np.ndarray:
        """The 8-d action for this step (``obs`` is unused: the expert reads privileged state)."""
        target = self.wrist_target()
        q = self.env.robot.inverse_kinematics(target.position, target.quaternion_xyzw, iterations=2)
        self.advance()
        return self.env.action_from_targets(q, target.closure, target.opposition)
