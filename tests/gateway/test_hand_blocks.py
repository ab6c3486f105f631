"""The msgpack block reader (gateway/hand_blocks.py): same result as the strict decode, or no result."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateway import codec, hand_blocks
from gateway.errors import ProtocolError
from gateway.hand_frames import HandFrameData
from gateway.hand_model import hand_rows
from gateway.joints import JOINT_SETS, from_openxr26

ROWS = hand_rows(np.array([0.1, -0.2, -0.4]), np.array([0.0, 0.0, 0.0, 1.0]), 0.3, 0.5)


def _frame(sides: tuple[str, ...] = ("left", "right"), n: int = 26, flags: int | None = None,
           head: bool = False) -> dict:
    rows = from_openxr26("arkit27", ROWS)[:n] if n > 26 else ROWS[:n]
    joints = [{"p": r[:3].tolist(), "q": r[3:7].tolist(), "r": float(r[7])} for r in rows]
    if flags is not None:
        for j in joints:
            j["flags"] = flags
    frame = {"type": "hand_frame", "seq": 7, "t_client_ns": 123_456_789,
             "hands": {side: {"joints": joints} for side in sides}}
    if head:
        frame["head"] = {"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 0.0, 1.0]}
    return frame


def _same(fast: HandFrameData, strict: HandFrameData) -> None:
    assert (fast.seq, fast.t_client_ns) == (strict.seq, strict.t_client_ns)
    assert np.array_equal(fast.rows, strict.rows, equal_nan=True) and fast.rows.dtype == strict.rows.dtype == np.float64
    assert np.array_equal(fast.flags, strict.flags) and fast.flags.dtype == strict.flags.dtype
    assert fast.hands.keys() == strict.hands.keys()
    assert (fast.head is None) == (strict.head is None)
    if fast.head is not None:
        assert np.array_equal(fast.head, strict.head, equal_nan=True)


def _outcome(decode, raw: bytes) -> HandFrameData | tuple[str, str]:
    try:
        return decode(raw)
    except ProtocolError as err:
        return err.code, err.message


@pytest.mark.parametrize("n", sorted({count for count, _ in JOINT_SETS.values()}))
@pytest.mark.parametrize("sides", [("left",), ("right",), ("left", "right"), ("right", "left")])
@pytest.mark.parametrize("flags", [None, 0, 7, 15])
def test_every_reference_layout_is_read_as_a_block_with_the_strict_values(n, sides, flags):
    raw = msgpack.packb(_frame(sides, n, flags, head=flags == 7))
    frame = codec._MSGPACK_BLOCK.decode(raw)
    assert hand_blocks.read(frame.hands) is not None
    _same(codec.decode(raw), codec.decode_strict(raw))


@pytest.mark.parametrize("change", ["flag 16", "int coordinate", "float32", "extra key", "key order", "mixed flags"])
def test_any_other_layout_is_left_to_the_strict_decode(change):
    frame = _frame(flags=15)
    joint = frame["hands"]["right"]["joints"][3]
    if change == "flag 16":
        joint["flags"] = 16
    elif change == "int coordinate":
        joint["p"][1] = 0
    elif change == "extra key":
        joint["x"] = 1.0
    elif change == "key order":
        frame["hands"]["right"]["joints"][3] = {"q": joint["q"], "p": joint["p"], "r": joint["r"], "flags": 15}
    elif change == "mixed flags":
        del joint["flags"]
    raw = msgpack.packb(frame, use_single_float=change == "float32")
    assert hand_blocks.read(codec._MSGPACK_BLOCK.decode(raw).hands) is None
    fast, strict = _outcome(codec.decode, raw), _outcome(codec.decode_strict, raw)
    if isinstance(strict, HandFrameData):
        _same(fast, strict)
    else:
        assert fast == strict


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.data())
def test_a_corrupted_frame_decodes_exactly_as_the_strict_decode(data):
    """Overwrite 1-3 bytes anywhere: the fast path returns the strict result or raises its very error."""
    raw = bytearray(msgpack.packb(_frame(flags=data.draw(st.sampled_from([None, 15])))))
    for _ in range(data.draw(st.integers(1, 3))):
        raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    fast, strict = _outcome(codec.decode, bytes(raw)), _outcome(codec.decode_strict, bytes(raw))
    if isinstance(strict, HandFrameData):
        assert isinstance(fast, HandFrameData)
        _same(fast, strict)
    elif isinstance(strict, tuple):
        assert fast == strict
    else:
        assert type(fast) is type(strict) and fast == strict
