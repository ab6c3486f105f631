"""Flow control under overload, as a discrete-event model: one gateway process, N headsets, no machine.

The gateway is one FIFO server (one event loop): a kept frame costs --frame-us of CPU, a dropped one
--drop-us (the WebSocket framing is paid either way, so dropping is barely cheaper). Its drop rule is
gateway/flow.py's (behind after SUSTAINED_S of frames older than half OVERLOAD_AGE_S, then frames older
than OVERLOAD_AGE_S are dropped and reported: the first of a run at once, then every DROP_REPORT_EVERY);
every ACK_EVERY kept frames are acked with their age. The clients follow either rule:

- `halving`: the advice before (skip every 2nd, 4th, 8th frame per report; halve the skipping after a
  second without one);
- `sendrate`: gateway/backoff.py (cut to 0.9 x the acknowledged rate on a late ack, halve on a report,
  +0.03 per fresh ack).

Being a model, it is immune to the machine's load; it shows the control loop, not the stack's costs.

    .venv/bin/python benchmarks/flow_control_model.py [--clients 50,75,100,150] [--frame-us 200 --drop-us 150]
"""

from __future__ import annotations

import argparse
import heapq
import json
import sys
from collections import deque
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.backoff import SendRate  # noqa: E402 - after the checkout is on the path
from gateway.flow import DROP_REPORT_EVERY, SUSTAINED_S  # noqa: E402
from gateway.protocol import ACK_EVERY, OVERLOAD_AGE_S  # noqa: E402

ARRIVE, SERVE, REPORT, ACK = range(4)


class Halving:
    """The client rule before: keep every `keep`-th frame, doubling per report, halving after a quiet second."""

    def __init__(self, rate_hz: float) -> None:  # noqa: ARG002
        self.keep, self.relax_at, self.seq = 1, 0.0, -1

    def ack(self, age_ms: float, now: float) -> None:
        pass

    def dropped(self, now: float) -> None:
        self.keep, self.relax_at = min(8, 2 * self.keep), now + 1.0

    def send(self, now: float) -> bool:
        self.seq += 1
        if self.keep > 1 and now > self.relax_at:
            self.keep, self.relax_at = self.keep // 2, now + 1.0
        return self.seq % self.keep == 0


class _SendRate(SendRate):
    def send(self, now: float) -> bool:  # noqa: ARG002
        return super().send()


def simulate(clients: int, rule: type, rate: float, seconds: float, frame_s: float, drop_s: float) -> dict:
    """One level: what was offered, sent, kept and dropped per second, the server's busy share, ack latency."""
    heads = [rule(rate) for _ in range(clients)]
    behind_since: list[float | None] = [None] * clients
    run, unacked = [0] * clients, [0] * clients
    events = [(k * 0.6180339887 % 1.0 / rate, ARRIVE, k, 0.0) for k in range(clients)]
    heapq.heapify(events)
    fifo: deque[tuple[float, int]] = deque()
    idle, busy, sent, kept, dropped, latency = True, 0.0, 0, 0, 0, []
    while events:
        t, kind, k, value = heapq.heappop(events)
        if kind == ARRIVE and t < seconds:
            heapq.heappush(events, (t + 1.0 / rate, ARRIVE, k, 0.0))
            if heads[k].send(t):
                sent += 1
                fifo.append((t, k))
                if idle:
                    idle = False
                    heapq.heappush(events, (t, SERVE, -1, 0.0))
        elif kind == SERVE:
            if not fifo:
                idle = True
                continue
            sent_at, k = fifo.popleft()
            age = t - sent_at
            if age <= OVERLOAD_AGE_S / 2:
                behind_since[k] = None
            elif behind_since[k] is None:
                behind_since[k] = t
            drop = age > OVERLOAD_AGE_S and t - behind_since[k] >= SUSTAINED_S
            cost = drop_s if drop else frame_s
            if drop:
                dropped, run[k] = dropped + 1, run[k] + 1
                if run[k] == 1 or run[k] % DROP_REPORT_EVERY == 0:
                    heapq.heappush(events, (t + cost, REPORT, k, 0.0))
            else:
                kept, run[k], unacked[k] = kept + 1, 0, unacked[k] + 1
                if unacked[k] == ACK_EVERY:
                    unacked[k] = 0
                    heapq.heappush(events, (t + cost, ACK, k, 1e3 * age))
                    latency.append(t + cost - sent_at)
            busy += cost if t < seconds else 0.0
            heapq.heappush(events, (t + cost, SERVE, -1, 0.0))
        elif kind == REPORT:
            heads[k].dropped(t)
        elif kind == ACK:
            heads[k].ack(value, t)
    lat = 1e3 * np.array(latency)
    return {"clients": clients, "rule": rule.__name__.strip("_").lower(), "offered_fps": clients * rate,
            "sent_fps": round(sent / seconds), "kept_fps": round(kept / seconds),
            "dropped_fps": round(dropped / seconds), "capacity_fps": round(1 / frame_s),
            "busy_pct": round(100 * busy / seconds), "p50_ms": round(float(np.median(lat)), 1),
            "p99_ms": round(float(np.percentile(lat, 99)), 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", default="50,75,100,150")
    ap.add_argument("--rate", type=float, default=90.0)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--frame-us", type=float, default=200.0, help="CPU per kept frame (framing included).")
    ap.add_argument("--drop-us", type=float, default=150.0, help="CPU per dropped frame (framing + stamp).")
    args = ap.parse_args()
    for rule in (Halving, _SendRate):
        for n in (int(c) for c in args.clients.split(",")):
            print(json.dumps(simulate(n, rule, args.rate, args.seconds, args.frame_us / 1e6, args.drop_us / 1e6)))


if __name__ == "__main__":
    main()
