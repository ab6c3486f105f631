"""Flow control: frames older than OVERLOAD_AGE_S are dropped unrecorded and reported; nothing acked is lost."""

from __future__ import annotations

import msgpack

from gateway.flow import DROP_REPORT_EVERY
from gateway.protocol import MAX_FRAME_AGE_S, OVERLOAD_AGE_S
from tests.gateway.helpers import Harness, frame, hello, run

NOW = 1_800_000_000_000_000_000


def _frame(seq: int, age_s: float) -> bytes:
    return msgpack.packb(frame(seq, t_ns=NOW - int(age_s * 1e9)))


def _stream(ages: list[float]) -> tuple[Harness, list[dict]]:
    """Frames 0.. with the given ages (s) on a fixed server clock, in a record-only episode."""
    async def scenario() -> tuple[Harness, list[dict]]:
        h = Harness()
        h.conn.clock = lambda: NOW
        await h.feed(msgpack.packb(hello()), msgpack.packb({"type": "start_episode", "dataset": "d",
                                                            "task": "bottle", "control": "none"}))
        return h, await h.feed(*(_frame(seq, age) for seq, age in enumerate(ages)))

    return run(scenario())


def _recorded(h: Harness) -> list[int]:
    return h.conn.episode.recorder._frames["scalars"].array()[:, 0].tolist()


def test_a_backlog_is_dropped_reported_and_never_acknowledged() -> None:
    old = OVERLOAD_AGE_S + 0.1
    ages = [0.0] * 3 + [old] * 70 + [0.0] * 6  # seq 3 is read in full (it makes the gateway look), 4..72 dropped
    h, replies = _stream(ages)
    drops = [m for m in replies if m["type"] == "frames_dropped"]
    assert [(m["first_seq"], m["last_seq"], m["count"]) for m in drops] == [
        (4, 4, 1), (5, 5 + DROP_REPORT_EVERY - 1, DROP_REPORT_EVERY), (35, 64, 30), (65, 72, 8)]
    assert all(m["max_age_s"] == OVERLOAD_AGE_S for m in drops) and h.errors() == []
    recorded = _recorded(h)
    assert recorded == [0, 1, 2, 3, 73, 74, 75, 76, 77, 78]
    dropped = {s for m in drops for s in range(m["first_seq"], m["last_seq"] + 1)}
    assert not dropped & set(recorded) and dropped | set(recorded) == set(range(len(ages)))
    acks = [m["last_seq"] for m in replies if m["type"] == "ack"]
    assert acks == [2, 74, 77] and all(s in recorded for s in acks)
    # every dropped run is reported before the ack that passes over it
    order = [m["type"] for m in replies]
    assert order.index("ack", order.index("frames_dropped")) > max(i for i, t in enumerate(order)
                                                                   if t == "frames_dropped")


def test_an_isolated_late_frame_is_recorded_as_stale_not_dropped() -> None:
    h, replies = _stream([0.0, 0.01, MAX_FRAME_AGE_S + 0.01, 0.02] * 6)  # late, but the gateway is not behind
    assert [m["type"] for m in replies] == ["ack"] * 8 and _recorded(h) == list(range(24))
    assert h.conn.flow.dropped == 0 and not h.conn.flow.behind
    assert h.conn.episode.recorder._frames["scalars"].array()[:, 3].tolist() == [0, 0, 1, 0] * 6  # hand.stale


def test_a_late_frame_after_a_drop_run_is_kept_when_it_is_fresh_enough() -> None:
    old = OVERLOAD_AGE_S + 0.05
    h, replies = _stream([0.0, old, old, OVERLOAD_AGE_S * 0.9, 0.0, 0.0])
    assert [(m["first_seq"], m["count"]) for m in replies if m["type"] == "frames_dropped"] == [(2, 1)]
    assert _recorded(h) == [0, 1, 3, 4, 5]  # 1 read in full (not yet behind), 3 old but under the limit


def test_duplicates_and_errors_behind_are_still_reported_as_such() -> None:
    old = OVERLOAD_AGE_S + 0.1

    async def scenario() -> list[dict]:
        h = Harness()
        h.conn.clock = lambda: NOW
        await h.feed(msgpack.packb(hello()))
        await h.feed(_frame(0, 0.0), _frame(1, old))  # now behind
        return await h.feed(_frame(1, old), msgpack.packb({"type": "hand_frame", "seq": "x"}), _frame(2, old))

    replies = run(scenario())
    assert [(m["type"], m.get("code")) for m in replies] == [("error", "duplicate_seq"), ("error", "invalid_message"),
                                                             ("frames_dropped", None)]


def test_a_slow_client_clock_never_looks_like_a_backlog_but_a_backlog_does() -> None:
    from gateway.connection import ClockSync

    drifting, backlog = ClockSync(), ClockSync()
    second = 1_000_000_000
    ages = [drifting.age_s(int(t * second * (1 - 1e-4)), NOW + t * second) for t in range(3600)]  # 100 ppm, 1 h
    assert max(ages) < 0.001  # without the drift allowance the last frames would be 0.36 s "old"
    lags = [backlog.age_s(t * second // 100, NOW + t * second // 100 + t * second // 200) for t in range(100)]
    assert lags[-1] > OVERLOAD_AGE_S * 3  # a queue growing 0.5 s per s: ages grow as fast
