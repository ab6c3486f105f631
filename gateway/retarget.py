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


MIN_BONE_M = 1e-6
"""Bones shorter than this (coincident joints) carry no direction: their finger is left out."""


class UnusablePose(ValueError):
    """A frame that passed validation but cannot drive the robot (e.g. a palm without an orientation)."""


@dataclass(frozen=True)
class HandCommand:
    """What the operator's hand asks for, in the robot base frame (None: keep the last hand command)."""

    position: np.ndarray
    rotation: np.ndarray
    closure: float | None
    opposition: float | None


def _unit(v: np.ndarray) -> np.ndarray | None:
    """`v` normalised, or None when it is too short (or overflowed) to have a direction."""
    n = float(np.linalg.norm(v))
    return v / n if MIN_BONE_M < n < np.inf else None


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two unit vectors."""
    return float(np.arccos(np.clip(a @ b, -1.0, 1.0)))


def finger_closure(rows: np.ndarray) -> float | None:
    """Mean over the four fingers of MCP+PIP+DIP flexion, scaled from open (0) to fist (1).

    A finger with a degenerate bone (coincident joints) is left out; None when no finger is usable.
    """
    span = float(np.sum(FLEX_CLOSED - FLEX_OPEN))
    values = []
    with np.errstate(over="ignore", invalid="ignore"):  # huge but finite joints overflow to inf: _unit drops them
        for ids in FINGERS.values():
            bones = [_unit(b) for b in np.diff(rows[list(ids), :3], axis=0)]
            if any(b is None for b in bones):
                continue
            flex = sum(_angle(bones[k], bones[k + 1]) for k in range(3))
            values.append((flex - float(np.sum(FLEX_OPEN))) / span)
    return float(np.clip(np.mean(values), 0.0, 1.0)) if values else None


def thumb_opposition(rows: np.ndarray, palm_rot: np.ndarray) -> float | None:
    """Where the thumb metacarpal points between alongside the index (0) and across the palm (1); None if degenerate."""
    with np.errstate(over="ignore", invalid="ignore"):
        d = _unit(palm_rot.T @ (rows[THUMB[1], :3] - rows[THUMB[0], :3]))
    if d is None:
        return None
    to_rest, to_opp = _angle(d, THUMB_REST), _angle(d, THUMB_OPPOSED)
    return float(np.clip(to_rest / max(to_rest + to_opp, 1e-9), 0.0, 1.0))


def hand_command(rows: np.ndarray) -> HandCommand:
    """Palm pose (robot palm convention), closure and opposition of one hand's (26, 8) base-frame rows.

    Raises UnusablePose when the palm has no usable pose (a palm joint not flagged valid is not checked
    by the protocol, so its quaternion may be anything finite).
    """
    quat, position = rows[PALM, 3:7], rows[PALM, :3]
    with np.errstate(over="ignore"):  # a huge quaternion's norm is inf: rejected just below
        norm = float(np.linalg.norm(quat))
    if not (0.5 < norm < 2.0 and np.isfinite(position).all()):
        raise UnusablePose(f"palm pose unusable (quaternion norm {norm:.3g})")
    palm_rot = quat_to_matrix(quat)
    return HandCommand(position.copy(), palm_rot @ JOINT_TO_EE, finger_closure(rows), thumb_opposition(rows, palm_rot))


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
    """Move `r_from` toward `r_to` by `alpha` of the way, at most `limit` rad (axis-angle).

    The axis comes from the relative quaternion, which stays well defined at a half turn (a flipped
    palm), where the skew part of the matrix vanishes.
    """
    q = matrix_to_quat(r_from.T @ r_to)
    sin_half = float(np.linalg.norm(q[:3]))
    if sin_half < 1e-9:
        return r_to
    angle, axis = 2.0 * np.arctan2(sin_half, q[3]), q[:3] / sin_half
    step = min(alpha * angle, limit)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return r_from @ (np.eye(3) + np.sin(step) * k + (1 - np.cos(step)) * k @ k)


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
        """The 8-d action moving toward `cmd` after workspace clamp, low-pass and per-step delta clamp.

        Always finite and in [-1, 1]: anything else raises UnusablePose and leaves the filter state as it was.
        """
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
        closure, opposition = (h if c is None else h + s.alpha * (c - h)
                               for h, c in zip(self._hand, (cmd.closure, cmd.opposition), strict=True))
        q = self.env.robot.inverse_kinematics(pos, matrix_to_quat(rot))
        action = np.asarray(self.env.action_from_targets(q, closure, opposition), dtype=np.float32)
        if action.shape != (8,) or not np.isfinite(action).all():
            raise UnusablePose("retargeting gave a non-finite action")
        self._ref, self._hand = (pos, rot), (closure, opposition)
        return np.clip(action, -1.0, 1.0)

    def hold_action(self) -> np.ndarray:
        """Keep the arm where it is and the hand as last commanded; the next command re-anchors."""
        self._ref = None
        return np.array([0.0] * 6 + [2 * self._hand[0] - 1, 2 * self._hand[1] - 1], dtype=np.float32)
