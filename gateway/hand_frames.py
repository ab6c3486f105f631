"""`hand_frame`, the hot path: validated straight from the decoded msgpack/JSON object into numpy arrays.

At 50 headsets x 90 Hz x two hands the general pydantic path (validate into dicts and tuples, then copy
them into arrays) was most of the gateway's CPU. `parse` checks the one shape every real client sends
(exact Python types, no coercion) and builds the arrays in the same pass. Anything else, including every
input pydantic would coerce (numeric strings, 15.0 for an int) or reject, returns None so that the caller
falls back to `CLIENT_ADAPTER`: error codes, messages and coercions stay exactly pydantic's. The range,
count and pose checks that follow (handlers.handle_hand_frame) are shared by both paths.
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from typing import Any

import numpy as np

from gateway.protocol import HandFrame, Joint

_FRAME_KEYS = frozenset(("type", "seq", "t_client_ns", "hands", "head"))
_JOINT_KEYS = frozenset(("p", "q", "r", "flags"))
_POSE_KEYS = frozenset(("p", "q"))
_SIDES = frozenset(("left", "right"))
_INT_LIMIT = 2**63


class HandFrameData:
    """A validated `hand_frame`: per side the client-order rows [p, q, r] (n, 8) and flags (n,)."""

    __slots__ = ("seq", "t_client_ns", "hands", "head")
    type = "hand_frame"

    def __init__(self, seq: int, t_client_ns: int, hands: dict[str, tuple[np.ndarray, np.ndarray]],
                 head: np.ndarray | None) -> None:
        self.seq, self.t_client_ns, self.hands, self.head = seq, t_client_ns, hands, head


def joint_arrays(joints: Sequence[Joint]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 8) float64 rows and (n,) int64 flags of already-validated joints (the pydantic path)."""
    rows = np.array([(*j["p"], *j["q"], j.get("r", 0.0)) for j in joints], dtype=np.float64).reshape(-1, 8)
    return rows, np.array([j.get("flags", 15) for j in joints], dtype=np.int64)


def from_model(msg: HandFrame) -> HandFrameData:
    """The arrays of a frame pydantic validated."""
    head = None if msg.head is None else np.array([*msg.head.p, *msg.head.q, 0.0])
    return HandFrameData(msg.seq, msg.t_client_ns, {side: joint_arrays(hand["joints"])
                                                    for side, hand in msg.hands.items()}, head)


def _floats(values: list[Any]) -> np.ndarray | None:
    """A float64 array of plain numbers (int, float, bool), or None (text, None, nesting: left to pydantic).

    `array('d')` takes exactly what pydantic's lax float takes without coercing text, in one C pass.
    """
    try:
        return np.frombuffer(array("d", values), dtype=np.float64)
    except (TypeError, OverflowError):
        return None


def _hand(hand: Any) -> tuple[np.ndarray, np.ndarray] | None:
    if type(hand) is not dict or len(hand) != 1:
        return None
    joints = hand.get("joints")
    if type(joints) is not list or not joints:
        return None
    flat: list[Any] = []
    try:
        if not set().union(*joints) <= _JOINT_KEYS:  # unknown fields anywhere in the hand
            return None
        for j in joints:
            p, q = j["p"], j["q"]
            if type(p) is not list or type(q) is not list or len(p) != 3 or len(q) != 4:
                return None
            flat += p
            flat += q
            flat.append(j.get("r", 0.0))
        flags = array("q", [j.get("flags", 15) for j in joints])  # ints and bools only, as pydantic's int
    except (KeyError, TypeError, AttributeError, OverflowError):  # not an object, p or q missing, a bad flag
        return None
    rows = _floats(flat)
    if rows is None or min(flags) < 0 or max(flags) > 15:
        return None
    return rows.reshape(-1, 8), np.frombuffer(flags, dtype=np.int64)


def parse(obj: dict[str, Any]) -> HandFrameData | None:
    """The frame's arrays when `obj` (type hand_frame) is in the plain shape, else None (use pydantic)."""
    if not obj.keys() <= _FRAME_KEYS:
        return None
    seq, t_client_ns, hands = obj.get("seq"), obj.get("t_client_ns"), obj.get("hands")
    if type(seq) is not int or type(t_client_ns) is not int or type(hands) is not dict:
        return None
    if not (0 <= seq < _INT_LIMIT and 0 <= t_client_ns < _INT_LIMIT):
        return None
    out = {}
    for side, hand in hands.items():
        if side not in _SIDES:
            return None
        arrays = _hand(hand)
        if arrays is None:
            return None
        out[side] = arrays
    head = obj.get("head")
    if head is not None:
        if type(head) is not dict or head.keys() != _POSE_KEYS:
            return None
        p, q = head["p"], head["q"]
        if type(p) is not list or type(q) is not list or len(p) != 3 or len(q) != 4:
            return None
        head = _floats([*p, *q, 0.0])
        if head is None:
            return None
    return HandFrameData(seq, t_client_ns, out, head)
