"""Flow control: once behind, frames older than OVERLOAD_AGE_S are dropped unrecorded and reported; nothing acked
is lost, and a burst of late frames from a client that stalled is recorded whole."""

from __future__ import annotations

import msgpack

from gateway.connection import ClockSync
from gateway.flow import DROP_REPORT_EVERY, SUSTAINED_S
from gateway.protocol import MAX_FRAME_AGE_S, OVERLOAD_AGE_S
from tests.gateway.helpers import Harness, frame, hello, run

NOW = 1_800_000_000_000_000_000
PERIOD_NS = 1_000_000_000 // 90
OLD = OVERLOAD_AGE_S + 0.1


def _stream(ages: list[float], period_ns: int = PERIOD_NS) -> tuple[Harness, list[dict]]:
    """Frames 0.. read every `period_ns` of server time, each `age` (s) old, in a record-only episode."""
    async def scenario() -> tuple[Harness, list[dict]]:
        h = Harness()
        await h.feed(msgpack.packb(hello()), msgpack.packb({"type": "start_episode", "dataset": "d",
                                                            "task": "bottle", "control": "none"}))
        replies = []
        for seq, age in enumerate(ages):
            now = NOW + seq * period_ns
            h.conn.clock = lambda now=now: now
            replies += await h.feed(msgpack.packb(frame(seq, t_ns=now - int(age * 1e9))))
        return h, replies

    return run(scenario())


def _recorded(h: Harness) -> list[int]:
    return h.conn.episode.recorder.arrays()["hand.seq"].tolist()


def _stale(h: Harness) -> list[bool]:
    return h.conn.episode.recorder.arrays()["hand.stale"].tolist()


def _drops(replies: list[dict]) -> list[tuple[int, int, int]]:
    return [(m["first_seq"], m["last_seq"], m["count"]) for m in replies if m["type"] == "frames_dropped"]


def test_a_sustained_backlog_is_dropped_reported_and_never_acknowledged() -> None:
    ages = [0.0] * 3 + [OLD] * 70 + [0.0] * 6
    h, replies = _stream(ages)
    first = 3 + -(-int(SUSTAINED_S * 1e9) // PERIOD_NS)  # old since seq 3: the gateway is behind from here
    assert first == 26
    assert _drops(replies) == [(26, 26, 1), (27, 26 + DROP_REPORT_EVERY, DROP_REPORT_EVERY), (57, 72, 16)]
    assert all(m["max_age_s"] == OVERLOAD_AGE_S for m in replies if m["type"] == "frames_dropped")
    recorded = _recorded(h)
    assert recorded == [*range(26), *range(73, 79)] and h.errors() == []
    assert all(_stale(h)[3:26]) and not any(_stale(h)[:3])  # recorded before: as stale
    acks = [m["last_seq"] for m in replies if m["type"] == "ack"]
    assert acks == recorded[2::3]  # every ack is of a recorded frame ...
    order = [m["type"] for m in replies]
    last_report = max(i for i, t in enumerate(order) if t == "frames_dropped")
    assert order.index("ack", last_report) > last_report and replies[last_report + 1]["last_seq"] > 72  # ... after


def test_a_burst_of_late_frames_from_a_stalled_client_is_recorded_whole() -> None:
    stall = [0.33 - i * PERIOD_NS / 1e9 for i in range(30)]  # 30 frames captured during a 0.33 s stall ...
    h, replies = _stream([0.0] * 3 + stall + [0.0] * 3, period_ns=10_000)  # ... read 10 µs apart
    assert _drops(replies) == [] and _recorded(h) == list(range(36))


def test_an_isolated_late_frame_is_recorded_as_stale_not_dropped() -> None:
    h, replies = _stream([0.0, 0.01, MAX_FRAME_AGE_S + 0.01, 0.02] * 6)
    assert [m["type"] for m in replies] == ["ack"] * 8 and _recorded(h) == list(range(24))
    assert h.conn.flow.dropped == 0 and not h.conn.flow.active
    assert _stale(h) == [False, False, True, False] * 6


def test_a_frame_under_the_limit_ends_nothing_but_is_kept() -> None:
    ages = [0.0] + [OLD] * 30 + [OVERLOAD_AGE_S * 0.9, 0.0, 0.0]
    h, replies = _stream(ages)
    assert _drops(replies) == [(24, 24, 1), (25, 30, 6)]
    assert _recorded(h) == [*range(24), 31, 32, 33]


def test_duplicates_and_errors_behind_are_still_reported_as_such() -> None:
    async def scenario() -> list[dict]:
        h = Harness()
        await h.feed(msgpack.packb(hello()))
        h.conn.clock = lambda: NOW
        await h.feed(msgpack.packb(frame(0, t_ns=NOW)), msgpack.packb(frame(1, t_ns=NOW - int(OLD * 1e9))))
        h.conn.clock = lambda: NOW + int(SUSTAINED_S * 1e9)  # behind for long enough
        return await h.feed(msgpack.packb(frame(1, t_ns=NOW)), msgpack.packb({"type": "hand_frame", "seq": "x"}),
                            msgpack.packb(frame(2, t_ns=NOW - int(OLD * 1e9))))

    replies = run(scenario())
    assert [(m["type"], m.get("code")) for m in replies] == [("error", "duplicate_seq"), ("error", "invalid_message"),
                                                             ("frames_dropped", None)]


def test_a_slow_client_clock_never_looks_like_a_backlog_but_a_backlog_does() -> None:
    drifting, backlog = ClockSync(), ClockSync()
    second = 1_000_000_000
    ages = [drifting.age_s(int(t * second * (1 - 1e-4)), NOW + t * second) for t in range(3600)]  # 100 ppm, 1 h
    assert max(ages) < 0.001  # without the drift allowance the last frames would be 0.36 s "old"
    lags = [backlog.age_s(t * second // 100, NOW + t * second // 100 + t * second // 200) for t in range(100)]
    assert lags[-1] > OVERLOAD_AGE_S * 3  # a queue growing 0.5 s per s: ages grow as fast


def _ack_times(ages_s: list[float]) -> list[tuple[int, int]]:
    """(acked seq, last frame read when the writer sent it) for frames fed back to back, each `age` (s) late."""
    async def scenario() -> list[tuple[int, int]]:
        h = Harness()
        sent_at: list[tuple[int, int]] = []

        async def send(data: bytes) -> None:
            msg = msgpack.unpackb(data)
            if msg["type"] == "ack":
                sent_at.append((msg["last_seq"], h.conn.last_seq))

        h.conn.send = send
        h.conn.clock = lambda: NOW
        await h.feed(msgpack.packb(hello()))
        for seq, age in enumerate(ages_s):  # back to back, as from a full socket buffer
            await h.conn.receive(msgpack.packb(frame(seq, t_ns=NOW - int(age * 1e9))))
        await h.conn.flush()
        return sent_at

    return run(scenario())


def test_an_ack_is_sent_before_the_next_frame_is_read_when_frames_come_in_late() -> None:
    """A reader behind (frames buffered, read late) does not hold its acks until it has read them all."""
    assert _ack_times([0.0] + [0.005 * k for k in range(1, 9)]) == [(2, 2), (5, 5), (8, 8)]


def test_fresh_frames_cost_no_extra_yield_their_acks_go_when_the_reader_waits() -> None:
    assert _ack_times([0.0] * 9) == [(2, 8), (5, 8), (8, 8)]


def test_every_ack_says_how_late_its_frame_arrived() -> None:
    ages = [0.0, 0.0, 0.004, 0.0, 0.01, 0.025, 0.0, 0.0, 0.0]
    _, replies = _stream(ages)
    assert [(m["last_seq"], m["age_ms"]) for m in replies if m["type"] == "ack"] == [(2, 4.0), (5, 25.0), (8, 0.0)]
