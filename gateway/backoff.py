"""A headset's side of flow control (docs/protocol.md 1.10): how many of its tracking frames to send.

The client keeps a send fraction `f` and sends a tracking frame whenever its credit (f per frame)
reaches one; `seq` counts every tracking frame, sent or not. Each `ack` says how late its frame reached
the gateway (`age_ms`). A late ack cuts f at once to a little under the rate the gateway has been
acknowledging this client's frames (its share of what the gateway can process now), a `frames_dropped`
halves it, and fresh acks raise it again in small steps; at most one change per HOLD_S, so a backlog
that is already draining does not cut twice. Cutting to the acknowledged rate, instead of halving per
report and doubling back each second, keeps an overloaded gateway busy with frames it can keep, rather
than swinging between a backlog and idling.
"""

from __future__ import annotations

from collections import deque

LATE_MS = 30.0  # an ack of a frame this late: the gateway is falling behind
FRESH_MS = 15.0  # an ack of a frame this fresh: there is room for more
HOLD_S = 0.1  # at most one change of the fraction this often
MIN_FRACTION = 1 / 8  # a told client still sends every 8th frame
RAISE_STEP = 0.03  # fraction regained per fresh ack (after HOLD_S)
SHARE = 0.9  # cut to this share of the acknowledged rate (the backlog drains at the remaining 10 %)
RATE_WINDOW = 8  # acks over which the acknowledged rate is measured


class SendRate:
    """Which tracking frames to send; feed it every `ack` and `frames_dropped` with the time (s)."""

    def __init__(self, rate_hz: float, ack_every: int = 3) -> None:
        self.rate_hz, self.ack_every = rate_hz, ack_every
        self.fraction, self.credit, self.hold_until = 1.0, 0.0, 0.0
        self.acks: deque[float] = deque(maxlen=RATE_WINDOW)

    def send(self) -> bool:
        """Whether to send the next tracking frame."""
        self.credit += self.fraction
        if self.credit >= 1.0:
            self.credit -= 1.0
            return True
        return False

    def acked_hz(self) -> float | None:
        """Frames per second the gateway has acknowledged lately (None before enough acks)."""
        if len(self.acks) < 3 or self.acks[-1] <= self.acks[0]:
            return None
        return self.ack_every * (len(self.acks) - 1) / (self.acks[-1] - self.acks[0])

    def ack(self, age_ms: float | None, now: float) -> None:
        self.acks.append(now)
        if age_ms is None or now < self.hold_until:
            return
        if age_ms > LATE_MS:
            acked = self.acked_hz()
            share = 1.0 if acked is None else SHARE * acked / self.rate_hz
            self._set(min(0.8 * self.fraction, share), now)
        elif age_ms < FRESH_MS and self.fraction < 1.0:
            self._set(self.fraction + RAISE_STEP, now)

    def dropped(self, now: float) -> None:
        if now >= self.hold_until:
            self._set(self.fraction / 2, now)

    def _set(self, fraction: float, now: float) -> None:
        self.fraction, self.hold_until = min(1.0, max(MIN_FRACTION, fraction)), now + HOLD_S
