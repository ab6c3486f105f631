"""The client side of flow control: gateway/backoff.py, and the simulated headset that follows it."""

from __future__ import annotations

import asyncio

import msgpack

from gateway import backoff
from gateway.backoff import SendRate
from gateway.headset import Headset, HeadsetOptions, Summary, _Client


def _sent(rate: SendRate, frames: int) -> list[int]:
    return [seq for seq in range(frames) if rate.send()]


def test_a_late_ack_cuts_the_fraction_to_the_acknowledged_rate_at_once() -> None:
    rate = SendRate(rate_hz=90.0)
    assert _sent(rate, 9) == list(range(9))
    for i in range(8):  # acks of 3 frames every 0.1 s: the gateway keeps 30 of the 90 frames/s
        rate.ack(5.0, now=i * 0.1)
    assert rate.fraction == 1.0
    rate.ack(backoff.LATE_MS + 1, now=0.8)
    assert abs(rate.fraction - backoff.SHARE * 30 / 90) < 1e-9
    sent = _sent(rate, 300)
    assert abs(len(sent) - 90) <= 1 and max(b - a for a, b in zip(sent, sent[1:], strict=False)) == 4  # evenly
    rate.ack(backoff.LATE_MS + 50, now=0.8 + backoff.HOLD_S / 2)  # the same backlog, still draining: no second cut
    assert abs(rate.fraction - 0.3) < 1e-9


def test_a_drop_report_halves_and_fresh_acks_win_the_rate_back_step_by_step() -> None:
    rate = SendRate(rate_hz=90.0)
    rate.dropped(now=0.0)
    assert rate.fraction == 0.5 and _sent(rate, 8) == [1, 3, 5, 7]
    for _ in range(5):
        rate.dropped(now=0.05)  # within HOLD_S of the cut: one backlog, one cut
    assert rate.fraction == 0.5
    t = 0.0
    while rate.fraction < 1.0:
        t += backoff.HOLD_S
        rate.ack(backoff.FRESH_MS - 1, now=t)
    assert abs(t - backoff.HOLD_S * -(-0.5 // backoff.RAISE_STEP)) < 1e-6  # +RAISE_STEP per HOLD_S, up to 1
    for k in range(10):
        rate.dropped(now=10.0 + k * backoff.HOLD_S)
    assert rate.fraction == backoff.MIN_FRACTION  # a told client still sends every 8th frame


class _Socket:
    """A websocket that delivers `incoming`, then stays open; records what is sent."""

    def __init__(self, incoming: list[dict]) -> None:
        self.incoming, self.sent = [msgpack.packb(m) for m in incoming], []

    def __aiter__(self):  # noqa: ANN204
        return self._messages()

    async def _messages(self):  # noqa: ANN202
        for raw in self.incoming:
            yield raw
        await asyncio.Event().wait()

    async def send(self, data: bytes) -> None:
        self.sent.append(msgpack.unpackb(data))


class _Operator:
    """Done after `frames` tracking frames."""

    def __init__(self, frames: int) -> None:
        self.frames, self.asked = frames, 0

    @property
    def done(self) -> bool:
        return self.asked >= self.frames

    def joints(self, now: float) -> list[dict]:  # noqa: ARG002
        self.asked += 1
        return [{"p": [0.0, 0.0, 0.0], "q": [0.0, 0.0, 0.0, 1.0], "r": 0.01, "flags": 15}] * 26


def test_the_sim_headset_honours_frames_dropped() -> None:
    async def scenario() -> tuple[_Socket, Summary, Headset]:
        headset = Headset(HeadsetOptions(url="ws://unused", token="t", task="bottle", dataset="d", rate_hz=2000.0))
        ws = _Socket([{"type": "frames_dropped", "first_seq": 1, "last_seq": 4, "count": 4, "max_age_s": 0.15}])
        client = _Client(ws, binary=True, summary=headset.summary, rate_hz=2000.0)
        await asyncio.sleep(0.01)  # the reader takes the report
        await headset._stream(client, _Operator(frames=20))  # skipped ticks never ask the operator for a hand
        client.reader.cancel()
        return ws, headset.summary, headset

    ws, summary, headset = asyncio.run(scenario())
    seqs = [m["seq"] for m in ws.sent]
    assert summary.frames_dropped == 4 and len(seqs) == 20 == summary.frames_sent
    assert seqs == list(range(2, 41, 2)) and summary.frames_shed == 20  # every 2nd tracking frame; seq counts all
    assert headset.seq == 40


def test_at_twice_the_capacity_the_rule_keeps_the_gateway_busy_and_the_latency_bounded() -> None:
    """In the load-immune model (benchmarks/flow_control_model.py), 100 headsets at 90 Hz against 5,000 frames/s."""
    import importlib
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    model = importlib.import_module("flow_control_model")
    level = {"clients": 100, "rate": 90.0, "seconds": 6.0, "frame_s": 200e-6, "drop_s": 150e-6}
    new, old = model.simulate(rule=model._SendRate, **level), model.simulate(rule=model.Halving, **level)
    assert new["kept_fps"] > 0.85 * new["capacity_fps"] and new["p99_ms"] < 250 and new["busy_pct"] > 85
    assert old["kept_fps"] < 0.75 * old["capacity_fps"]  # the rule before: a backlog, then idling
