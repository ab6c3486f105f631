"""Retargeting: a tracked hand (robot base frame) -> palm target + closure + opposition -> 8-d sim action.

Choice: a small analytic mapping, not dex-retargeting. The sim's hand is commanded by two synergies
(closure, opposition), so a 6-joint optimiser would be projected onto two numbers anyway; the analytic
map is exact on the hand model (tests/gateway/test_retarget.py) and costs ~50 us instead of an SLSQP
solve, and it needs no pinocchio/nlopt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gateway.frames import matrix_to_quat, quat_to_matrix
from gateway.hand_model import FLEX_CLOSED, FLEX_OPEN, THUMB_OPPOSED, THUMB_REST
from gateway.joints import FINGERS, PALM, THUMB

# Robot palm frame (x fingers, y little finger, z palm normal) in OpenXR palm-joint axes.
JOINT_TO_EE = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class HandCommand:
    """What the operator's hand asks for, in the robot base frame."""

    position: np.ndarray
    rotation: np.ndarray
    closure: float
    opposition: float


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


def finger_closure(rows: np.ndarray) -> float:
    """Mean over the four fingers of MCP+PIP+DIP flexion, scaled from open (0) to fist (1)."""
    span = float(np.sum(FLEX_CLOSED - FLEX_OPEN))
    values = []
    for ids in FINGERS.values():
        bones = np.diff(rows[list(ids), :3], axis=0)
        flex = sum(_angle(bones[k], bones[k + 1]) for k in range(3))
        values.append((flex - float(np.sum(FLEX_OPEN))) / span)
    return float(np.clip(np.mean(values), 0.0, 1.0))


def thumb_opposition(rows: np.ndarray) -> float:
    """Where the thumb metacarpal points between alongside the index (0) and across the palm (1)."""
    palm_rot = quat_to_matrix(rows[PALM, 3:7])
    d = palm_rot.T @ (rows[THUMB[1], :3] - rows[THUMB[0], :3])
    to_rest, to_opp = _angle(d, THUMB_REST), _angle(d, THUMB_OPPOSED)
    return float(np.clip(to_rest / max(to_rest + to_opp, 1e-9), 0.0, 1.0))


def hand_command(rows: np.ndarray) -> HandCommand:
    """Palm pose (robot palm convention), closure and opposition of one hand's (26, 8) base-frame rows."""
    rotation = quat_to_matrix(rows[PALM, 3:7]) @ JOINT_TO_EE
    return HandCommand(rows[PALM, :3].copy(), rotation, finger_closure(rows), thumb_opposition(rows))


def ee_to_palm_joint(position: np.ndarray, quat_xyzw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of the palm mapping: the OpenXR palm-joint pose that commands this robot palm pose."""
    return np.asarray(position, dtype=float), matrix_to_quat(quat_to_matrix(np.asarray(quat_xyzw)) @ JOINT_TO_EE.T)


@dataclass(frozen=True)
class Safety:
    """Limits applied to every command before it reaches the robot."""

    workspace_low: tuple[float, float, float] = (0.05, -0.60, 0.02)
    """Workspace box (m, base frame): the palm target is clamped into it."""
    workspace_high: tuple[float, float, float] = (0.85, 0.60, 0.70)
    max_step_m: float = 0.03
    """Largest change of the palm target per control step (m)."""
    max_step_rad: float = 0.25
    """Largest change of the palm orientation target per control step (rad)."""
    alpha: float = 0.6
    """Low-pass factor per control step (1 = no filtering)."""


def _rotation_step(r_from: np.ndarray, r_to: np.ndarray, limit: float, alpha: float) -> np.ndarray:
    """Move `r_from` toward `r_to` by `alpha` of the way, at most `limit` rad (axis-angle)."""
    rel = r_from.T @ r_to
    angle = _angle_of(rel)
    if angle < 1e-9:
        return r_to
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]]) / (2 * np.sin(angle))
    step = min(alpha * angle, limit)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return r_from @ (np.eye(3) + np.sin(step) * k + (1 - np.cos(step)) * k @ k)


def _angle_of(rel: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0)))


@dataclass
class Retargeter:
    """Turns hand commands into actions for one env (`env.unwrapped`), with filter, clamps and hold."""

    env: object
    safety: Safety = field(default_factory=Safety)
    _ref: tuple[np.ndarray, np.ndarray] | None = None
    _hand: tuple[float, float] = (0.0, 0.0)

    def reset_reference(self) -> None:
        """Re-anchor the filtered target at the robot's current palm pose (after a hold or clutch)."""
        pos, quat = self.env.robot.end_effector_pose()
        self._ref = (np.asarray(pos, dtype=float), quat_to_matrix(np.asarray(quat, dtype=float)))

    def action(self, cmd: HandCommand) -> np.ndarray:
        """The 8-d action moving toward `cmd` after workspace clamp, low-pass and per-step delta clamp."""
        s = self.safety
        if self._ref is None:
            self.reset_reference()
        ref_pos, ref_rot = self._ref
        goal = np.clip(cmd.position, s.workspace_low, s.workspace_high)
        delta = s.alpha * (goal - ref_pos)
        norm = float(np.linalg.norm(delta))
        if norm > s.max_step_m:
            delta *= s.max_step_m / norm
        pos = ref_pos + delta
        rot = _rotation_step(ref_rot, cmd.rotation, s.max_step_rad, s.alpha)
        self._ref = (pos, rot)
        closure = self._hand[0] + s.alpha * (cmd.closure - self._hand[0])
        opposition = self._hand[1] + s.alpha * (cmd.opposition - self._hand[1])
        self._hand = (closure, opposition)
        q = self.env.robot.inverse_kinematics(pos, matrix_to_quat(rot))
        return np.asarray(self.env.action_from_targets(q, closure, opposition), dtype=np.float32)

    def hold_action(self) -> np.ndarray:
        """Keep the arm where it is and the hand as last commanded; the next command re-anchors."""
        self._ref = None
        return np.array([0.0] * 6 + [2 * self._hand[0] - 1, 2 * self._hand[1] - 1], dtype=np.float32)
