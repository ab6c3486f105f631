"""`hand_frame`, the hot path: a decoded (already strictly typed) frame as numpy arrays.

codec decodes the frame into `protocol.HandFrame` in one C pass with every type check; this module
only copies the numbers into arrays: one flat list per frame, one `struct.pack` of it, so the
range, count and pose checks that follow (handlers.handle_hand_frame) run as a few array operations.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from functools import cache

import numpy as np
from msgspec.structs import astuple

from gateway.protocol import HandFrame, HandFrameBlock, Joint


class HandFrameData:
    """A validated `hand_frame`: every hand's client-order rows [p, q, r] stacked in `rows` (n, 8) with
    their `flags` (n,), and per side views of both (`hands`: side -> (rows, flags))."""

    __slots__ = ("seq", "t_client_ns", "rows", "flags", "hands", "head")
    type = "hand_frame"

    def __init__(self, seq: int, t_client_ns: int, rows: np.ndarray, flags: np.ndarray,
                 counts: Sequence[tuple[str, int]], head: np.ndarray | None) -> None:
        self.seq, self.t_client_ns, self.rows, self.flags, self.head = seq, t_client_ns, rows, flags, head
        self.hands: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        start = 0
        for side, count in counts:
            self.hands[side] = rows[start:start + count], flags[start:start + count]
            start += count


@cache
def _packer(kind: str, n: int) -> Callable[..., bytes]:
    return struct.Struct(f"={n}{kind}").pack


def joint_arrays(joints: Sequence[Joint]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 8) float64 rows [p, q, r] and (n,) int64 flags of validated joints.

    One loop that unpacks each Struct in C (`astuple`) and one `struct.pack` of all the numbers: a third
    of the cost of converting the same list with `array('d', ...)` or `np.array`.
    """
    flat: list[float] = []
    flags: list[int] = []
    extend, append, append_flag = flat.extend, flat.append, flags.append
    for p, q, r, f in map(astuple, joints):
        extend(p)
        extend(q)
        append(r)
        append_flag(f)
    n = len(flags)
    return np.frombuffer(_packer("d", 8 * n)(*flat), dtype=np.float64).reshape(n, 8), \
        np.frombuffer(_packer("q", n)(*flags), dtype=np.int64)


def from_struct(msg: HandFrame) -> HandFrameData:
    """The arrays of a decoded frame (every hand's joints in one pass)."""
    joints = [j for hand in msg.hands.values() for j in hand.joints]
    rows, flags = joint_arrays(joints)
    counts = [(side, len(hand.joints)) for side, hand in msg.hands.items()]
    return HandFrameData(msg.seq, msg.t_client_ns, rows, flags, counts, _head_row(msg))


def from_block(msg: HandFrameBlock, rows: np.ndarray, flags: np.ndarray,
               counts: tuple[tuple[str, int], ...]) -> HandFrameData:
    """A frame whose hands gateway/hand_blocks.py read as one block."""
    return HandFrameData(msg.seq, msg.t_client_ns, rows, flags, counts, _head_row(msg))


def _head_row(msg: HandFrame | HandFrameBlock) -> np.ndarray | None:
    head = msg.head
    return None if head is None else np.array([*head.p, *head.q, 0.0])
