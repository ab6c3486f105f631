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
    """A validated `hand_frame`: every hand's client-order rows [p, q, r] stacked in `rows` (n, 8) with
    their `flags` (n,), and per side views of both (`hands`: side -> (rows, flags))."""

    __slots__ = ("seq", "t_client_ns", "rows", "flags", "hands", "head")
    type = "hand_frame"

    def __init__(self, seq: int, t_client_ns: int, rows: np.ndarray, flags: np.ndarray,
                 counts: list[tuple[str, int]], head: np.ndarray | None) -> None:
        self.seq, self.t_client_ns, self.rows, self.flags, self.head = seq, t_client_ns, rows, flags, head
        self.hands: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        start = 0
        for side, count in counts:
            self.hands[side] = rows[start:start + count], flags[start:start + count]
            start += count


def joint_arrays(joints: Sequence[Joint]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 8) float64 rows and (n,) int64 flags of already-validated joints (the pydantic path)."""
    rows = np.array([(*j["p"], *j["q"], j.get("r", 0.0)) for j in joints], dtype=np.float64).reshape(-1, 8)
    return rows, np.array([j.get("flags", 15) for j in joints], dtype=np.int64)


def from_model(msg: HandFrame) -> HandFrameData:
    """The arrays of a frame pydantic validated."""
    head = None if msg.head is None else np.array([*msg.head.p, *msg.head.q, 0.0])
    arrays = [joint_arrays(hand["joints"]) for hand in msg.hands.values()]
    rows = np.concatenate([r for r, _ in arrays]) if arrays else np.zeros((0, 8))
    flags = np.concatenate([f for _, f in arrays]) if arrays else np.zeros(0, dtype=np.int64)
    counts = [(side, len(hand["joints"])) for side, hand in msg.hands.items()]
    return HandFrameData(msg.seq, msg.t_client_ns, rows, flags, counts, head)


def _floats(values: list[Any]) -> np.ndarray | None:
    """A float64 array of plain numbers (int, float, bool), or None (text, None, nesting: left to pydantic).

    `array('d')` takes exactly what pydantic's lax float takes without coercing text, in one C pass.
    """
    try:
        return np.frombuffer(array("d", values), dtype=np.float64)
    except (TypeError, OverflowError):
        return None


def _hands(hands: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, list[tuple[str, int]]] | None:
    """Stacked rows, flags and (side, joint count) of every hand, or None when any is not plain.

    One pass over the joints: anything that is not a list of 3 and a list of 4 plain numbers fails the
    length check or `array('d')` (text, None, objects, nesting), so no per-joint type checks are needed.
    """
    flat: list[Any] = []
    flags: list[Any] = []
    counts = []
    try:
        for side, hand in hands.items():
            if side not in _SIDES or type(hand) is not dict or len(hand) != 1:
                return None
            joints = hand["joints"]
            if type(joints) is not list or not joints or not set().union(*joints) <= _JOINT_KEYS:
                return None  # not a list, empty, or unknown fields anywhere in the hand
            for j in joints:
                p, q = j["p"], j["q"]
                if len(p) != 3 or len(q) != 4:
                    return None
                flat += p
                flat += q
                flat.append(j.get("r", 0.0))
                flags.append(j.get("flags", 15))
            counts.append((side, len(joints)))
        flag_arr = array("q", flags)  # ints and bools only, as pydantic's int
    except (KeyError, TypeError, AttributeError, OverflowError):  # not an object, p or q missing, a bad flag
        return None
    rows = _floats(flat)
    if rows is None or (flags and (min(flags) < 0 or max(flags) > 15)):
        return None
    return rows.reshape(-1, 8), np.frombuffer(flag_arr, dtype=np.int64), counts


def parse(obj: dict[str, Any]) -> HandFrameData | None:
    """The frame's arrays when `obj` (type hand_frame) is in the plain shape, else None (use pydantic)."""
    if not obj.keys() <= _FRAME_KEYS:
        return None
    seq, t_client_ns, hands = obj.get("seq"), obj.get("t_client_ns"), obj.get("hands")
    if type(seq) is not int or type(t_client_ns) is not int or type(hands) is not dict:
        return None
    if not (0 <= seq < _INT_LIMIT and 0 <= t_client_ns < _INT_LIMIT):
        return None
    stacked = _hands(hands)
    if stacked is None:
        return None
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
    return HandFrameData(seq, t_client_ns, *stacked, head)
