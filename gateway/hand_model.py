"""A plausible right-hand model: palm pose + finger closure + thumb opposition -> 26 OpenXR joints.

Hand-local axes follow the OpenXR palm joint: -z toward the fingertips, +y out of the back of the hand,
+x toward the little finger (right hand). Flexion ranges are those `gateway.retarget` inverts.
"""

from __future__ import annotations

import numpy as np

from gateway.frames import matrix_to_quat, quat_mul, quat_to_matrix
from gateway.joints import FINGERS, NUM_JOINTS, PALM, THUMB, WRIST

# Per finger: x offset of the knuckle (m), and proximal, intermediate, distal bone lengths (m).
FINGER_GEOMETRY = {"index": (-0.024, (0.040, 0.024, 0.020)), "middle": (-0.002, (0.045, 0.028, 0.021)),
                   "ring": (0.018, (0.042, 0.026, 0.021)), "little": (0.036, (0.033, 0.019, 0.018))}
METACARPAL_Z, KNUCKLE_Z = 0.035, -0.035
FLEX_OPEN = np.radians([10.0, 10.0, 5.0])  # MCP, PIP, DIP flexion of a relaxed open hand
FLEX_CLOSED = np.radians([80.0, 95.0, 65.0])  # ... of a power-grasp fist
THUMB_BASE = np.array([-0.020, -0.012, 0.030])
THUMB_REST = np.array([-0.55, -0.15, -0.82]) / np.linalg.norm([-0.55, -0.15, -0.82])
THUMB_OPPOSED = np.array([0.25, -0.75, -0.60]) / np.linalg.norm([0.25, -0.75, -0.60])
THUMB_BONES = (0.045, 0.032, 0.028)
THUMB_FLEX_CLOSED = np.radians([35.0, 50.0])
RADIUS = 0.009


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _frame_along(direction: np.ndarray) -> np.ndarray:
    """Joint axes with -z along `direction` and +y as close to the back of the hand as possible."""
    z = -direction / np.linalg.norm(direction)
    y = np.array([0.0, 1.0, 0.0]) - z[1] * z
    y = y / np.linalg.norm(y) if np.linalg.norm(y) > 1e-6 else np.array([1.0, 0.0, 0.0])
    return np.column_stack([np.cross(y, z), y, z])


def _slerp_dir(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    theta = np.arccos(np.clip(a @ b, -1.0, 1.0))
    return (np.sin((1 - u) * theta) * a + np.sin(u * theta) * b) / np.sin(theta)


def _bend(direction: np.ndarray, angle: float) -> np.ndarray:
    """Rotate `direction` by `angle` toward the palm side (-y)."""
    toward = np.array([0.0, -1.0, 0.0]) - direction * direction[1] * -1.0
    toward = toward / np.linalg.norm(toward)
    return np.cos(angle) * direction + np.sin(angle) * toward


def local_hand(closure: float, opposition: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions (26, 3), rotation matrices (26, 3, 3)) in the palm joint frame."""
    pos, rot = np.zeros((NUM_JOINTS, 3)), np.repeat(np.eye(3)[None], NUM_JOINTS, axis=0)
    pos[WRIST] = (0.0, 0.0, 0.05)
    flex = FLEX_OPEN + float(np.clip(closure, 0, 1)) * (FLEX_CLOSED - FLEX_OPEN)
    for name, (x, lengths) in FINGER_GEOMETRY.items():
        ids = FINGERS[name]
        pos[ids[0]], pos[ids[1]] = (x, 0.0, METACARPAL_Z), (x, 0.0, KNUCKLE_Z)
        phi = 0.0
        for k, length in enumerate(lengths):
            phi += flex[k]
            rot[ids[1 + k]] = _rot_x(-phi)
            pos[ids[2 + k]] = pos[ids[1 + k]] + length * (rot[ids[1 + k]] @ np.array([0.0, 0.0, -1.0]))
        rot[ids[4]] = rot[ids[3]]
    direction = _slerp_dir(THUMB_REST, THUMB_OPPOSED, float(np.clip(opposition, 0, 1)))
    bends = (0.0, *(float(np.clip(closure, 0, 1)) * THUMB_FLEX_CLOSED))
    pos[THUMB[0]] = THUMB_BASE
    for k, length in enumerate(THUMB_BONES):
        direction = _bend(direction, bends[k])
        rot[THUMB[k]] = _frame_along(direction)
        pos[THUMB[k + 1]] = pos[THUMB[k]] + length * direction
    rot[THUMB[3]] = rot[THUMB[2]]
    return pos, rot


def hand_rows(palm_pos: np.ndarray, palm_quat: np.ndarray, closure: float, opposition: float) -> np.ndarray:
    """(26, 8) OpenXR rows of a right hand whose palm joint is at the given pose."""
    pos, rot = local_hand(closure, opposition)
    r_palm = quat_to_matrix(np.asarray(palm_quat, dtype=float))
    rows = np.empty((NUM_JOINTS, 8))
    rows[:, :3] = pos @ r_palm.T + palm_pos
    local_q = np.array([matrix_to_quat(r) for r in rot])
    rows[:, 3:7] = quat_mul(np.broadcast_to(np.asarray(palm_quat, dtype=float), local_q.shape), local_q)
    rows[:, 7] = RADIUS
    rows[PALM, 7] = 0.02
    return rows
