"""Every kind of bad input gets an error code (and the seq); stream-breaking ones close the socket."""

from __future__ import annotations

import copy
import json

import msgpack
import pytest

from tests.gateway.helpers import GOOD_TOKEN, Harness, frame, hello, run


def _frame_with(mutate) -> dict:  # noqa: ANN001
    f = frame(7)
    mutate(f["hands"]["right"]["joints"])
    return f


def _set(idx: int, key: str, value):  # noqa: ANN001, ANN202
    def mutate(joints: list) -> None:
        joints[idx][key] = value
    return mutate


NAN = float("nan")
# (name, raw message after a good hello, expected error code, expected close code or None)
CASES = [
    ("malformed_json", '{"type": "hand_frame", "seq": ', "invalid_format", None),
    ("malformed_msgpack", b"\xc1\xff\x00garbage", "invalid_format", None),
    ("not_an_object", "[1, 2, 3]", "invalid_format", None),
    ("unknown_type", {"type": "teleport", "seq": 3}, "unknown_type", None),
    ("no_type", {"seq": 3}, "invalid_message", None),
    ("missing_field", {"type": "hand_frame", "seq": 4, "hands": {}}, "missing_field", None),
    ("wrong_joint_count", _frame_with(lambda j: j.pop()), "joint_count", None),
    ("nan", _frame_with(_set(3, "p", [NAN, 0.0, 0.0])), "non_finite", None),
    ("inf", _frame_with(_set(3, "q", [0.0, 0.0, 0.0, float("inf")])), "non_finite", None),
    ("nan_radius", _frame_with(_set(7, "r", NAN)), "non_finite", None),
    ("quaternion_off_unit", _frame_with(_set(5, "q", [0.0, 0.0, 0.0, 1.02])), "bad_quaternion", None),
    ("absurd_position", _frame_with(_set(9, "p", [0.0, 500.0, 0.0])), "out_of_range", None),
    ("too_big", json.dumps({**frame(8), "pad": "x" * 70_000}), "message_too_big", 1009),
    ("bad_version", hello(protocol="2.0"), "already_hello", None),
]


@pytest.mark.parametrize(("name", "raw", "code", "close"), CASES, ids=[c[0] for c in CASES])
def test_bad_message_gets_error_code(name: str, raw, code: str, close: int | None) -> None:  # noqa: ANN001
    async def scenario() -> None:
        h = Harness()
        await h.feed(hello())
        replies = await h.feed(copy.deepcopy(raw) if isinstance(raw, dict) else raw)
        errors = [m for m in replies if m["type"] == "error"]
        assert [e["code"] for e in errors] == [code], replies
        if isinstance(raw, dict) and "seq" in raw:
            assert errors[0]["seq"] == raw["seq"]
        assert (h.closed[0] if h.closed else None) == close
        if close is None:  # the connection keeps serving
            assert [m["type"] for m in await h.feed({"type": "ping"})] == ["pong"]

    run(scenario())


def test_msgpack_frames_are_accepted_and_answered_in_msgpack() -> None:
    async def scenario() -> None:
        h = Harness()
        await h.feed(msgpack.packb(hello()))
        replies = await h.feed(*(msgpack.packb(frame(i)) for i in range(3)))
        assert [m["type"] for m in replies] == ["ack"] and replies[0]["last_seq"] == 2

    run(scenario())


def test_duplicate_and_out_of_order_seq_are_reported_and_ignored() -> None:
    async def scenario() -> None:
        h = Harness()
        await h.feed(hello(), frame(5))
        replies = await h.feed(frame(5), frame(4))
        assert [(m["code"], m["seq"]) for m in replies] == [("duplicate_seq", 5), ("out_of_order", 4)]
        assert h.conn.last_seq == 5 and h.closed is None

    run(scenario())


@pytest.mark.parametrize(("token", "header"), [(None, None), ("dxl_wrong", None), (None, "dxl_wrong")])
def test_missing_or_wrong_token_closes_1008(token: str | None, header: str | None) -> None:
    async def scenario() -> None:
        h = Harness(header_token=header)
        replies = await h.feed(hello(token=token))
        assert [m.get("code") for m in replies] == ["unauthorized"]
        assert h.closed[0] == 1008

    run(scenario())


def test_header_token_is_enough() -> None:
    async def scenario() -> None:
        h = Harness(header_token=GOOD_TOKEN)
        replies = await h.feed(hello(token=None))
        assert replies[0]["type"] == "welcome" and h.closed is None

    run(scenario())


def test_frames_before_hello_close_1008() -> None:
    async def scenario() -> None:
        h = Harness(header_token=GOOD_TOKEN)
        replies = await h.feed(frame(1))
        assert [(m["code"], m["seq"]) for m in replies] == [("hello_required", 1)]
        assert h.closed[0] == 1008
        assert await h.feed(hello()) == []  # nothing is processed after the close

    run(scenario())


def test_unsupported_protocol_version_closes_1003() -> None:
    async def scenario() -> None:
        h = Harness()
        replies = await h.feed(hello(protocol="2.0"))
        assert [m["code"] for m in replies] == ["unsupported_version"] and h.closed[0] == 1003

    run(scenario())


def test_a_flood_of_errors_closes_1008_but_sparse_errors_never_do() -> None:
    """A token bucket: 100 errors at once are answered, the 101st closes; one a second for hours is fine."""
    now_ns = [0]

    async def scenario() -> None:
        sparse, flood = Harness(), Harness()
        for h in (sparse, flood):
            h.conn.clock = lambda: now_ns[0]
            await h.feed(hello())
        for _ in range(500):  # one bad message a second for 500 s: five times the burst in total
            now_ns[0] += 1_000_000_000
            await sparse.feed({"type": "teleport"})
        assert sparse.closed is None and sparse.errors() == ["unknown_type"] * 500
        assert [m["type"] for m in await sparse.feed({"type": "ping"})] == ["pong"]
        for _ in range(100):
            await flood.feed({"type": "teleport"})
        assert flood.closed is None
        await flood.feed({"type": "teleport"})
        assert flood.closed == (1008, "too many errors")

    run(scenario())


def test_error_budget_refills_at_its_sustained_rate() -> None:
    from gateway.connection import ERROR_BURST, ERROR_REFILL_PER_S, ErrorBudget

    budget = ErrorBudget()
    assert all(budget.spend(0.0) for _ in range(ERROR_BURST)) and not budget.spend(0.0)
    refill_s = 5.0
    assert all(budget.spend(refill_s) for _ in range(int(refill_s * ERROR_REFILL_PER_S) - 1))
    assert not budget.spend(refill_s)  # the overdrawn error above is paid back first
