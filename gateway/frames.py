"""Coordinate frames: client frames to OpenXR, then one calibrated transform to the robot base (REP-103)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worker.sim.rotations import matrix_to_quat

# OpenXR world (x right, y up, -z forward) -> robot base (x forward, y left, z up).
OPENXR_TO_BASE = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) xyzw quaternions."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def left_mul_matrix(a: np.ndarray) -> np.ndarray:
    """4x4 L(a) with a * b == L(a) @ b for xyzw quaternions (one matmul for many b)."""
    x, y, z, w = a
    return np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) xyzw -> (..., 3, 3)."""
    x, y, z, w = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def unity_to_openxr(rows: np.ndarray) -> np.ndarray:
    """Unity (left-handed, z forward) rows to OpenXR: position (x, y, -z), quaternion (-x, -y, z, w).

    This is the reflection diag(1, 1, -1) applied as a similarity, so it is its own inverse.
    """
    out = rows.copy()
    out[..., 2] *= -1
    out[..., 3:5] *= -1
    return out


@dataclass(frozen=True)
class Calibration:
    """Headset world (OpenXR convention) to robot base: p_base = R p + t, R_joint_base = R R_joint."""

    rotation: np.ndarray
    translation: np.ndarray

    @classmethod
    def default(cls) -> Calibration:
        """Axes swapped OpenXR -> REP-103, origins coincident (what an uncalibrated headset gets)."""
        return cls(OPENXR_TO_BASE.copy(), np.zeros(3))

    @classmethod
    def from_pose(cls, p: tuple[float, float, float], q: tuple[float, float, float, float]) -> Calibration:
        return cls(quat_to_matrix(np.asarray(q, dtype=float)), np.asarray(p, dtype=float))

    def as_pose(self) -> dict[str, list[float]]:
        return {"p": self.translation.tolist(), "q": matrix_to_quat(self.rotation).tolist()}

    def __post_init__(self) -> None:
        object.__setattr__(self, "_left", left_mul_matrix(matrix_to_quat(self.rotation)).T)

    def apply(self, rows: np.ndarray) -> np.ndarray:
        """Rows (..., 8) from the headset world to the robot base (joint-local axes keep OpenXR meaning)."""
        out = rows.copy()
        out[..., :3] = rows[..., :3] @ self.rotation.T + self.translation
        out[..., 3:7] = rows[..., 3:7] @ self._left
        return out

    def inverse(self) -> Calibration:
        return Calibration(self.rotation.T, -self.rotation.T @ self.translation)


def to_base(frame: str, rows: np.ndarray, calibration: Calibration) -> np.ndarray:
    """Client-frame rows to the robot base frame: handedness first, then the calibrated transform."""
    return calibration.apply(unity_to_openxr(rows) if frame == "unity" else rows)
