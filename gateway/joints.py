"""Hand joint sets: every client vocabulary converted, in this one place, to canonical `openxr26`.

Rows are `[px, py, pz, qx, qy, qz, qw, radius]`; OpenXR order is PALM = 0, WRIST = 1, ... LITTLE_TIP = 25.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gateway.errors import ProtocolError
from gateway.protocol import Joint

NUM_JOINTS = 26
PALM, WRIST = 0, 1
THUMB = (2, 3, 4, 5)  # metacarpal, proximal, distal, tip
FINGERS = {"index": (6, 7, 8, 9, 10), "middle": (11, 12, 13, 14, 15), "ring": (16, 17, 18, 19, 20),
           "little": (21, 22, 23, 24, 25)}  # metacarpal, proximal, intermediate, distal, tip
POSITION_VALID, ORIENTATION_VALID, POSITION_TRACKED, ORIENTATION_TRACKED = 0x2, 0x1, 0x8, 0x4
TRACKED = POSITION_TRACKED | ORIENTATION_TRACKED

# For each joint set: its joint count and, per OpenXR index, the source index (-1: synthesised palm).
_WRIST_FIRST = [1, 0, *range(2, 26)]  # MRTK2 TrackedHandJoint 1..26 and Unity XR Hands array order
_NO_PALM = [-1, *range(0, 25)]  # WebXR: wrist at 0; ARKit: same first 25, forearm joints 25-26 dropped
JOINT_SETS: dict[str, tuple[int, list[int]]] = {
    "openxr26": (26, list(range(26))),
    "mrtk2": (26, _WRIST_FIRST),
    "xrhands": (26, _WRIST_FIRST),
    "webxr25": (25, _NO_PALM),
    "arkit27": (27, _NO_PALM),
}
_INDEX = {name: np.array(index) for name, (_, index) in JOINT_SETS.items()}
_MIDDLE_METACARPAL, _MIDDLE_PROXIMAL = 11, 12


def to_openxr26(joint_set: str, joints: Sequence[Joint], seq: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(26, 8) float64 rows and (26,) flags in OpenXR order; raises on a count that does not match the set."""
    from gateway.hand_frames import joint_arrays

    return rows_to_openxr26(joint_set, *joint_arrays(joints), seq)


def rows_to_openxr26(joint_set: str, src: np.ndarray, src_flags: np.ndarray,
                     seq: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """`to_openxr26` of client-order (n, 8) rows and (n,) flags (what `hand_frames` decodes)."""
    count, index = JOINT_SETS[joint_set]
    if len(src) != count:
        raise ProtocolError("joint_count", f"joint set {joint_set} has {count} joints, frame has {len(src)}",
                            seq=seq)
    if joint_set == "openxr26":
        return src, src_flags
    if index[0] >= 0:
        return src[_INDEX[joint_set]], src_flags[_INDEX[joint_set]]
    rows = np.empty((NUM_JOINTS, 8))
    flags = np.empty(NUM_JOINTS, dtype=np.int64)
    rows[1:], flags[1:] = src[index[1:]], src_flags[index[1:]]
    meta, prox = rows[_MIDDLE_METACARPAL], rows[_MIDDLE_PROXIMAL]  # palm: centre of the middle metacarpal
    rows[PALM] = np.concatenate([(meta[:3] + prox[:3]) / 2, meta[3:7], meta[7:]])
    flags[PALM] = flags[_MIDDLE_METACARPAL] & flags[_MIDDLE_PROXIMAL]
    return rows, flags


def from_openxr26(joint_set: str, rows: np.ndarray) -> np.ndarray:
    """Inverse of `to_openxr26` for rows (clients and tests use it; extra ARKit forearm joints copy the wrist)."""
    count, index = JOINT_SETS[joint_set]
    out = np.repeat(rows[WRIST:WRIST + 1], count, axis=0)
    for oxr, src in enumerate(index):
        if src >= 0:
            out[src] = rows[oxr]
    return out
