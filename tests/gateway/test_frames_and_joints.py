"""Joint sets convert to canonical openxr26 in one place; Unity and OpenXR frames reach the same base pose."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.frames import OPENXR_TO_BASE, Calibration, quat_mul, quat_to_matrix, to_base, unity_to_openxr
from gateway.hand_model import hand_rows
from gateway.joints import JOINT_SETS, from_openxr26, to_openxr26
from gateway.protocol import Joint


def _rows() -> np.ndarray:
    q = np.array([0.2, -0.1, 0.3, 0.9]) / np.linalg.norm([0.2, -0.1, 0.3, 0.9])
    return hand_rows(np.array([0.1, 1.2, -0.4]), q, 0.4, 0.6)


def _joints(rows: np.ndarray) -> list[Joint]:
    return [Joint(p=tuple(r[:3]), q=tuple(r[3:7]), r=float(r[7])) for r in rows]


@pytest.mark.parametrize("joint_set", sorted(JOINT_SETS))
def test_every_joint_set_converts_to_openxr26(joint_set: str) -> None:
    rows = _rows()
    back, flags = to_openxr26(joint_set, _joints(from_openxr26(joint_set, rows)))
    tol = 0.03 if joint_set in ("webxr25", "arkit27") else 1e-9  # their palm is synthesised
    assert np.allclose(back[1:], rows[1:]) and np.allclose(back[0, :3], rows[0, :3], atol=tol)
    assert (flags == 15).all()


def test_mrtk2_puts_wrist_before_palm() -> None:
    rows = _rows()
    mrtk = from_openxr26("mrtk2", rows)
    assert np.allclose(mrtk[0], rows[1]) and np.allclose(mrtk[1], rows[0])


def test_unity_and_openxr_clients_reach_the_same_base_pose() -> None:
    rows, cal = _rows(), Calibration(OPENXR_TO_BASE, np.array([0.2, 0.0, -1.0]))
    assert np.allclose(to_base("unity", unity_to_openxr(rows), cal), to_base("openxr", rows, cal))


def test_openxr_forward_is_robot_x_and_up_is_z() -> None:
    cal = Calibration.default()
    p = to_base("openxr", np.array([[0.0, 1.0, -2.0, 0, 0, 0, 1, 0]]), cal)[0, :3]
    assert np.allclose(p, [2.0, 0.0, 1.0])


def test_rotation_of_joints_is_left_multiplied() -> None:
    cal, rows = Calibration.default(), _rows()
    out = to_base("openxr", rows, cal)
    assert np.allclose(quat_to_matrix(out[5, 3:7]), OPENXR_TO_BASE @ quat_to_matrix(rows[5, 3:7]))
    assert np.allclose(quat_mul(np.array([0, 0, 0, 1.0]), rows[:, 3:7]), rows[:, 3:7])
