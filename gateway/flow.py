"""Flow control: a gateway that falls behind drops frames too old to matter, cheaply, and says which.

Frames queue in the socket when they arrive faster than the gateway processes them, and each queued
frame adds to every later frame's latency. Once a frame older than half of OVERLOAD_AGE_S comes in
(the hand_frame handler passes each accepted frame's age to `saw`), the connection first reads only the
stamp (type, seq, t_client_ns: a few µs, the joints are skipped in C) of each frame. When frames have
come in that old for SUSTAINED_S, the gateway is behind, and a frame older than OVERLOAD_AGE_S is
dropped: not validated, not recorded, not acknowledged, and reported in a `frames_dropped` message (the
first drop of a run at once, then every DROP_REPORT_EVERY drops, the rest when the run ends, which is
always before the next `ack`). A burst of late frames from a client or network that stalled drains in
a few ms and loses nothing; a backlog drains at the cost of reading it (the WebSocket framing is paid
for a dropped frame too), so it is the clients that must send less: every `ack` carries its frame's
age (`age_ms`), which tells them long before anything is dropped (docs/protocol.md 1.10,
gateway/backoff.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import msgspec

from gateway.protocol import OVERLOAD_AGE_S

if TYPE_CHECKING:
    from gateway.connection import Connection

DROP_REPORT_EVERY = 30
SUSTAINED_S = 0.25  # old frames for this long: the gateway is behind (a burst of late frames drains sooner)


class _Stamp(msgspec.Struct):
    type: str
    seq: int = -1
    t_client_ns: int = -1


_STAMP_MSGPACK = msgspec.msgpack.Decoder(_Stamp)
_STAMP_JSON = msgspec.json.Decoder(_Stamp)


def _stamp(raw: str | bytes) -> _Stamp | None:
    """The stamp of a well-formed hand_frame, else None (the full decode reports what is wrong)."""
    try:
        stamp = _STAMP_JSON.decode(raw) if isinstance(raw, str) else _STAMP_MSGPACK.decode(raw)
    except msgspec.DecodeError:
        return None
    return stamp if stamp.type == "hand_frame" and stamp.seq >= 0 and stamp.t_client_ns >= 0 else None


@dataclass
class FlowControl:
    """One connection's drop state: since when frames come in old, the run of drops not yet reported."""

    behind_since_ns: int | None = None  # server time since which every frame read was older than half the limit
    first_seq: int = -1
    last_seq: int = -1
    count: int = 0
    in_run: bool = False
    dropped: int = 0  # over the connection's life

    @property
    def active(self) -> bool:
        """Whether `receive` must look at the next message here before decoding it."""
        return self.behind_since_ns is not None or self.count > 0

    def saw(self, age_s: float, t_server_ns: int) -> None:
        """The age of a frame read at `t_server_ns`: look at stamps first while frames come in old."""
        if age_s <= OVERLOAD_AGE_S / 2:
            self.behind_since_ns = None
        elif self.behind_since_ns is None:
            self.behind_since_ns = t_server_ns

    def drop(self, conn: Connection, raw: str | bytes) -> bool:
        """True when `raw` is a frame older than OVERLOAD_AGE_S read after SUSTAINED_S of old frames (dropped
        and counted); any other message ends the run of drops (reported first)."""
        stamp = _stamp(raw)
        if stamp is not None and stamp.seq > conn.last_seq:
            now = conn.clock()
            age = conn.sync.age_s(stamp.t_client_ns, now)
            self.saw(age, now)
            if age > OVERLOAD_AGE_S and now - self.behind_since_ns >= SUSTAINED_S * 1e9:
                if not self.count:
                    self.first_seq = stamp.seq
                self.last_seq, self.count, self.dropped = stamp.seq, self.count + 1, self.dropped + 1
                if not self.in_run or self.count >= DROP_REPORT_EVERY:
                    self.in_run = True
                    self.report(conn)
                return True
        self.in_run = False
        self.report(conn)
        return False

    def report(self, conn: Connection) -> None:
        """Send the pending `frames_dropped` (if any)."""
        if self.count:
            conn.emit({"type": "frames_dropped", "first_seq": self.first_seq, "last_seq": self.last_seq,
                       "count": self.count, "max_age_s": OVERLOAD_AGE_S})
            self.count = 0
