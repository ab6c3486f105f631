"""The msgpack `hand_frame` fast path gives exactly what the pydantic path gives: arrays, or the same error."""

from __future__ import annotations

import copy

import msgpack
import numpy as np
import pytest

from gateway import codec, hand_frames
from gateway.errors import from_exception
from gateway.hand_frames import HandFrameData
from tests.gateway.helpers import Harness, frame, hello, run


def _two_hands(**over) -> dict:  # noqa: ANN003
    f = frame(7, t_ns=1_718_000_000_123_456_789, **over)
    f["hands"]["left"] = copy.deepcopy(f["hands"]["right"])
    for j in f["hands"]["left"]["joints"]:
        j["p"][0] -= 0.4
    return f


def _mutate(path: tuple, value) -> dict:  # noqa: ANN001
    f = _two_hands()
    node = f
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return f


_DELETE = object()
J = ("hands", "right", "joints")
VARIANTS = {
    "plain": _two_hands(),
    "head": _two_hands(head={"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 0.0, 1.0]}),
    "head_none": _two_hands(head=None),
    "head_extra_key": _two_hands(head={"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 0.0, 1.0], "x": 1}),
    "head_short_q": _two_hands(head={"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 1.0]}),
    "no_hands": {"type": "hand_frame", "seq": 3, "t_client_ns": 5, "hands": {}},
    "flags_given": _mutate((*J, 0, "flags"), 3),
    "flags_bool": _mutate((*J, 0, "flags"), True),
    "flags_float": _mutate((*J, 0, "flags"), 15.0),
    "flags_too_big": _mutate((*J, 0, "flags"), 16),
    "flags_negative": _mutate((*J, 0, "flags"), -1),
    "flags_text": _mutate((*J, 0, "flags"), "15"),
    "int_coordinates": _mutate((*J, 2, "p"), [0, 1, 0]),
    "bool_coordinate": _mutate((*J, 2, "q"), [False, 0.0, 0.0, True]),
    "text_coordinate": _mutate((*J, 2, "p"), ["0.1", 0.2, 0.3]),
    "none_coordinate": _mutate((*J, 2, "p"), [None, 0.2, 0.3]),
    "nested_coordinate": _mutate((*J, 2, "p"), [[0.1], [0.2], [0.3]]),
    "huge_int_coordinate": _mutate((*J, 2, "p"), [2**64 - 1, 0.2, 0.3]),
    "short_p_long_q": _mutate((*J, 2), {"p": [0.1, 0.2], "q": [0.0, 0.0, 0.0, 1.0, 0.3]}),
    "no_radius": _mutate((*J, 2, "r"), _DELETE),
    "radius_text": _mutate((*J, 2, "r"), "x"),
    "missing_p": _mutate((*J, 2, "p"), _DELETE),
    "joint_extra_key": _mutate((*J, 2, "v"), [0.0, 0.0, 0.0]),
    "joint_not_object": _mutate((*J, 2), [0.1, 0.2]),
    "joint_is_text": _mutate((*J, 2), "pq"),
    "joints_empty": _mutate(J, []),
    "joints_not_list": _mutate(J, {"p": 1}),
    "hand_extra_key": _mutate(("hands", "right", "pinch"), 0.5),
    "unknown_side": _mutate(("hands", "middle"), {"joints": []}),
    "frame_extra_key": _mutate(("pad",), "x"),
    "missing_seq": _mutate(("seq",), _DELETE),
    "seq_bool": _mutate(("seq",), True),
    "seq_negative": _mutate(("seq",), -4),
    "seq_too_big": _mutate(("seq",), 2**63),
    "seq_float": _mutate(("seq",), 8.0),
    "t_text": _mutate(("t_client_ns",), "12"),
    "wrong_joint_count": _mutate(J, _two_hands()["hands"]["right"]["joints"][:-1]),
    "nan": _mutate((*J, 4, "p"), [float("nan"), 0.0, 0.0]),
    "nan_radius": _mutate((*J, 4, "r"), float("nan")),
    "big_radius": _mutate((*J, 4, "r"), 50.0),
}


def _slow_decode(raw: bytes):  # noqa: ANN202
    original = hand_frames.parse
    hand_frames.parse = lambda obj: None  # force the pydantic path
    try:
        return codec.decode(raw)
    finally:
        hand_frames.parse = original


def _outcome(decode, raw: bytes):  # noqa: ANN001, ANN202
    try:
        msg = decode(raw)
    except Exception as exc:  # noqa: BLE001
        err = from_exception(exc)
        return ("error", err.code, err.message)
    assert isinstance(msg, HandFrameData)
    return ("ok", msg.seq, msg.t_client_ns, {side: (rows.tolist(), flags.tolist()) for side, (rows, flags)
                                             in msg.hands.items()},
            None if msg.head is None else msg.head.tolist())


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_fast_path_matches_pydantic(name: str) -> None:
    raw = msgpack.packb(VARIANTS[name])
    fast, slow = _outcome(codec.decode, raw), _outcome(_slow_decode, raw)
    assert repr(fast) == repr(slow)  # repr: NaN == NaN


def test_plain_frames_take_the_fast_path() -> None:
    for name in ("plain", "head", "no_radius", "flags_given", "int_coordinates", "wrong_joint_count", "nan"):
        assert hand_frames.parse(msgpack.unpackb(msgpack.packb(VARIANTS[name]))) is not None, name
    for name in ("text_coordinate", "flags_float", "joint_extra_key", "seq_bool", "missing_p"):
        assert hand_frames.parse(msgpack.unpackb(msgpack.packb(VARIANTS[name]))) is None, name


def test_float32_msgpack_frames_are_accepted() -> None:
    raw = msgpack.packb(_two_hands(), use_single_float=True)
    ok, _, _, hands, _ = _outcome(codec.decode, raw)
    assert ok == "ok" and np.allclose(hands["right"][0], np.array(_outcome(_slow_decode, raw)[3]["right"][0]))


def test_fast_path_errors_reach_the_client_with_seq() -> None:
    async def scenario() -> list[tuple[str, int]]:
        h = Harness()
        await h.feed(msgpack.packb(hello()))
        replies = await h.feed(*(msgpack.packb(VARIANTS[n]) for n in ("wrong_joint_count", "nan", "flags_too_big")))
        return [(m["code"], m["seq"]) for m in replies]

    assert run(scenario()) == [("joint_count", 7), ("non_finite", 7), ("invalid_message", 7)]
