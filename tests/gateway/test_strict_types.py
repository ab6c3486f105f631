"""Strict message types: a value of the wrong JSON/msgpack type is `invalid_message`, never coerced or recorded.

Each case runs in both encodings; hand frames go to a record-only episode, so "not recorded" is the
recorder's frame count and the connection's last accepted seq staying where they were.
"""

from __future__ import annotations

import copy
import json
from typing import Any

import msgpack
import numpy as np
import pytest

from gateway import codec
from gateway.errors import ProtocolError
from gateway.hand_frames import HandFrameData
from tests.gateway.helpers import Harness, frame, hello, run

_DELETE = object()
J = ("hands", "right", "joints")


def _two_hands(**over: Any) -> dict:
    f = frame(7, t_ns=1_718_000_000_123_456_789, **over)
    f["hands"]["left"] = copy.deepcopy(f["hands"]["right"])
    for j in f["hands"]["left"]["joints"]:
        j["p"][0] -= 0.4
    return f


def _mutated(path: tuple, value: Any) -> dict:
    f = _two_hands()
    node = f
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return f


# A hand_frame field of the wrong type, per field: every one is invalid_message and not recorded.
WRONG_FRAME_TYPES = {
    "seq_text": (("seq",), "12"),
    "seq_bool": (("seq",), True),
    "seq_float": (("seq",), 8.0),
    "seq_null": (("seq",), None),
    "t_client_ns_text": (("t_client_ns",), "1718000000123456789"),
    "t_client_ns_bool": (("t_client_ns",), True),
    "t_client_ns_float": (("t_client_ns",), 1.7e18),
    "position_text": ((*J, 2, "p"), ["0.1", 0.2, 0.3]),
    "position_bool": ((*J, 2, "p"), [True, 0.2, 0.3]),
    "position_null": ((*J, 2, "p"), [None, 0.2, 0.3]),
    "position_nested": ((*J, 2, "p"), [[0.1], [0.2], [0.3]]),
    "position_is_text": ((*J, 2, "p"), "0.1,0.2,0.3"),
    "position_short": ((*J, 2, "p"), [0.1, 0.2]),
    "quaternion_text": ((*J, 2, "q"), ["0", "0", "0", "1"]),
    "quaternion_bool": ((*J, 2, "q"), [False, 0.0, 0.0, True]),
    "quaternion_long": ((*J, 2, "q"), [0.0, 0.0, 0.0, 1.0, 0.0]),
    "radius_text": ((*J, 2, "r"), "0.01"),
    "radius_bool": ((*J, 2, "r"), True),
    "flags_text": ((*J, 2, "flags"), "15"),
    "flags_bool": ((*J, 2, "flags"), True),
    "flags_float": ((*J, 2, "flags"), 15.0),
    "flags_too_big": ((*J, 2, "flags"), 16),
    "flags_negative": ((*J, 2, "flags"), -1),
    "head_position_text": (("head",), {"p": ["0", "1.6", "0"], "q": [0.0, 0.0, 0.0, 1.0]}),
    "head_extra_key": (("head",), {"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 0.0, 1.0], "x": 1}),
    "hands_not_object": (("hands",), [1, 2]),
    "hand_extra_key": (("hands", "right", "pinch"), 0.5),
    "unknown_side": (("hands", "middle"), {"joints": []}),
    "joint_extra_key": ((*J, 2, "v"), [0.0, 0.0, 0.0]),
    "joint_not_object": ((*J, 2), [0.1, 0.2]),
    "frame_extra_key": (("pad",), "x"),
    "seq_negative": (("seq",), -4),
    "seq_too_big": (("seq",), 2**63),
}

# Other messages: (message, what must not have changed).
WRONG_MESSAGE_TYPES = {
    "clutch_engaged_yes": {"type": "clutch", "engaged": "yes"},
    "clutch_engaged_one": {"type": "clutch", "engaged": 1},
    "clutch_engaged_text_true": {"type": "clutch", "engaged": "true"},
    "clutch_engaged_null": {"type": "clutch", "engaged": None},
    "ping_time_text": {"type": "ping", "t_client_ns": "5"},
    "ping_time_bool": {"type": "ping", "t_client_ns": True},
    "calibrate_use_stored_one": {"type": "calibrate", "use_stored": 1},
    "calibrate_position_text": {"type": "calibrate", "transform": {"p": ["0", 0.0, 0.0], "q": [0.0, 0.0, 0.0, 1.0]}},
    "start_frames_per_step_text": {"type": "start_episode", "dataset": "d", "task": "bottle", "frames_per_step": "2"},
    "start_frames_per_step_float": {"type": "start_episode", "dataset": "d", "task": "bottle", "frames_per_step": 2.0},
    "start_seed_text": {"type": "start_episode", "dataset": "d", "task": "bottle", "seed": "3"},
    "start_dataset_number": {"type": "start_episode", "dataset": 5, "task": "bottle"},
    "label_number": {"type": "label", "label": 1},
}

ENCODINGS = {"json": json.dumps, "msgpack": msgpack.packb}


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
@pytest.mark.parametrize("name", sorted(WRONG_FRAME_TYPES))
def test_hand_frame_field_of_wrong_type_is_invalid_and_not_recorded(name: str, encoding: str) -> None:
    path, value = WRONG_FRAME_TYPES[name]
    encode = ENCODINGS[encoding]

    async def scenario() -> None:
        h = Harness()
        await h.feed(encode(hello()), encode({"type": "start_episode", "dataset": "d", "task": "bottle",
                                              "control": "none"}))
        good = _two_hands()
        good["seq"] = 3
        await h.feed(encode(good))
        replies = await h.feed(encode(_mutated(path, value)))
        assert [(m["type"], m.get("code")) for m in replies] == [("error", "invalid_message")], replies
        assert h.conn.episode.recorder.num_frames == 1 and h.conn.last_seq == 3
        assert h.closed is None

    run(scenario())


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
@pytest.mark.parametrize("name", sorted(WRONG_MESSAGE_TYPES))
def test_message_field_of_wrong_type_is_invalid_and_changes_nothing(name: str, encoding: str) -> None:
    encode = ENCODINGS[encoding]

    async def scenario() -> None:
        h = Harness()
        await h.feed(encode(hello()))
        replies = await h.feed(encode(WRONG_MESSAGE_TYPES[name]))
        assert [(m["type"], m.get("code")) for m in replies] == [("error", "invalid_message")], replies
        assert h.conn.clutch is False and h.conn.episode is None and h.closed is None

    run(scenario())


@pytest.mark.parametrize("field", ["rate_hz", "device"])
@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
def test_hello_field_of_wrong_type_is_refused(field: str, encoding: str) -> None:
    async def scenario() -> None:
        h = Harness()
        replies = await h.feed(ENCODINGS[encoding](hello(**{field: "60" if field == "rate_hz" else 60})))
        assert [m.get("code") for m in replies] == ["invalid_message"] and h.conn.hello is None

    run(scenario())


@pytest.mark.parametrize("raw", [msgpack.packb([1, 2, 3]), msgpack.packb("hand_frame"), msgpack.packb(7),
                                 "[1, 2, 3]", '"hello"', "7"])
def test_a_message_that_is_not_a_map_is_invalid_format(raw: str | bytes) -> None:
    async def scenario() -> None:
        h = Harness()
        await h.feed(hello())
        replies = await h.feed(raw)
        assert [m.get("code") for m in replies] == ["invalid_format"] and h.closed is None

    run(scenario())


def test_the_same_frame_decodes_identically_from_json_msgpack_and_float32() -> None:
    f = _two_hands(head={"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 0.0, 1.0]})
    f["hands"]["right"]["joints"][3]["flags"] = 3
    del f["hands"]["right"]["joints"][4]["r"]
    a, b = codec.decode(json.dumps(f)), codec.decode(msgpack.packb(f))
    c = codec.decode(msgpack.packb(f, use_single_float=True))
    assert isinstance(a, HandFrameData) and (a.seq, a.t_client_ns) == (7, 1_718_000_000_123_456_789)
    assert np.array_equal(a.rows, b.rows) and np.array_equal(a.flags, b.flags) and np.allclose(a.rows, c.rows)
    assert list(a.hands) == ["right", "left"]  # rows stack the hands in the message's order
    assert a.flags[3] == 3 and a.rows[4, 7] == 0.0 and (np.delete(a.flags, 3) == 15).all()
    left, right = f["hands"]["left"]["joints"], f["hands"]["right"]["joints"]
    assert np.array_equal(a.hands["left"][0][5], [*left[5]["p"], *left[5]["q"], left[5]["r"]])
    assert np.array_equal(a.hands["right"][0][2, :3], right[2]["p"]) and a.head.tolist() == [0, 1.6, 0, 0, 0, 0, 1, 0]


def test_integer_coordinates_are_numbers() -> None:
    msg = codec.decode(msgpack.packb(_mutated((*J, 2, "p"), [0, 1, 0])))
    assert msg.hands["right"][0][2, :3].tolist() == [0.0, 1.0, 0.0]


@pytest.mark.parametrize(("raw", "code"), [
    (json.dumps({"type": "teleport", "seq": 3}), "unknown_type"),
    (msgpack.packb({"type": "teleport", "seq": 3}), "unknown_type"),
    (msgpack.packb({"seq": 3}), "invalid_message"),
    (msgpack.packb({"type": "hand_frame", "seq": 4, "hands": {}}), "missing_field"),
    (msgpack.packb(_mutated((*J, 2, "p"), _DELETE)), "missing_field"),
    (b"\xc1\xff\x00garbage", "invalid_format"),
    ('{"type": "hand_frame", "seq": ', "invalid_format"),
])
def test_decode_errors_carry_the_documented_code_and_seq(raw: str | bytes, code: str) -> None:
    with pytest.raises(ProtocolError) as err:
        codec.decode(raw)
    assert err.value.code == code
    if code != "invalid_format":
        assert err.value.seq in (3, 4, 7)


def test_a_json_nan_literal_is_non_finite_not_malformed() -> None:
    async def scenario() -> list[str]:
        h = Harness()
        await h.feed(hello())
        return [m.get("code") for m in await h.feed(json.dumps(_mutated((*J, 4, "p"), [float("nan"), 0.0, 0.0])))]

    assert run(scenario()) == ["non_finite"]
