"""One client connection: lifecycle, authentication, decoding, dispatch, and a bounded outbound queue.

The connection knows nothing about sockets: it takes a `send` and a `close` callable, so tests drive it
directly with raw frames (`await conn.receive(raw)`).
"""

from __future__ import annotations

import asyncio
import time
import uuid
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Any

from gateway import codec
from gateway.errors import CLOSE_POLICY, CLOSE_TOO_BIG, ProtocolError, from_exception
from gateway.flow import FlowControl
from gateway.frames import Calibration
from gateway.protocol import MAX_MESSAGE_BYTES, Hello
from gateway.recorder import EpisodeRecorder
from gateway.robot_session import RobotSession

OUTBOUND_QUEUE = 512
BACKLOG_AGE_S = 0.002  # a frame this late was buffered behind others: let the writer send its ack at once
ERROR_BURST = 100  # errors a client may make at once before it is closed ...
ERROR_REFILL_PER_S = 10.0  # ... and per second, sustained: sparse errors never add up to a close

Send = Callable[[str | bytes], Awaitable[None]]
Close = Callable[[int, str], Awaitable[None]]
Authenticate = Callable[[str | None], Awaitable[str | None]]


@dataclass
class Episode:
    """The episode being recorded on this connection (and its robot, unless record-only)."""

    recorder: EpisodeRecorder
    robot: RobotSession | None


MAX_CLOCK_DRIFT = 2e-4  # a client clock may run this much slower than ours (a quartz's ~5e-5, with margin)


@dataclass
class ClockSync:
    """Lower envelope of (server receive - client capture): frame age relative to the fastest frame.

    The envelope may rise by MAX_CLOCK_DRIFT of the time passed, so that a client clock that runs slow
    (0.18 s an hour at 50 ppm) never makes fresh frames look old; a real backlog grows far faster.
    """

    offset_ns: int | None = None
    at_ns: int = 0

    def age_s(self, t_client_ns: int, t_server_ns: int) -> float:
        diff = t_server_ns - t_client_ns
        if self.offset_ns is None:
            self.offset_ns = diff
        else:
            self.offset_ns = min(diff, self.offset_ns + int(MAX_CLOCK_DRIFT * max(0, t_server_ns - self.at_ns)))
        self.at_ns = t_server_ns
        return (diff - self.offset_ns) / 1e9


@dataclass
class ErrorBudget:
    """Token bucket of non-fatal errors: a burst of ERROR_BURST, refilled at ERROR_REFILL_PER_S."""

    tokens: float = ERROR_BURST
    last_s: float | None = None

    def spend(self, now_s: float) -> bool:
        """Take one error from the budget; False once it is overdrawn (the client is flooding errors)."""
        if self.last_s is not None:
            self.tokens = min(ERROR_BURST, self.tokens + max(0.0, now_s - self.last_s) * ERROR_REFILL_PER_S)
        self.last_s = now_s
        self.tokens -= 1
        return self.tokens >= 0


@dataclass
class Connection:
    """Protocol state of one client; feed it frames with `receive`, run `writer` as its one send task."""

    send: Send
    close: Close
    authenticate: Authenticate
    header_token: str | None = None
    calibrations: Any = None
    clock: Callable[[], int] = time.time_ns
    session_id: str = field(default_factory=lambda: uuid.uuid4().hex[:12])
    hello: Hello | None = None
    token: str | None = None  # the one hello authenticated: checked again at every start_episode
    operator: str = ""
    calibration: Calibration = field(default_factory=Calibration.default)
    clutch: bool = False
    last_seq: int = -1
    episode: Episode | None = None
    last_episode_id: int | None = None
    binary: bool = False
    closed: bool = False
    error_budget: ErrorBudget = field(default_factory=ErrorBudget)
    unacked: int = 0
    sync: ClockSync = field(default_factory=ClockSync)
    flow: FlowControl = field(default_factory=FlowControl)
    saving: asyncio.Future | None = None  # the last episode handed to the saver
    behind: bool = True  # the last message was read late (a backlog): yield to the writer after queuing a reply
    _queue: asyncio.Queue = field(default_factory=lambda: asyncio.Queue(OUTBOUND_QUEUE))

    # -- outbound ------------------------------------------------------------------------------------
    def emit(self, message: dict[str, Any]) -> None:
        """Queue a message; a client too slow to drain its queue is cut off, never waited for."""
        if self.closed:
            return
        try:
            self._queue.put_nowait(codec.encode(message, self.binary))
        except asyncio.QueueFull:
            self.shutdown(CLOSE_POLICY, "outbound queue full: client too slow")

    def error(self, err: ProtocolError) -> None:
        self.emit({"type": "error", "code": err.code, "message": err.message, "seq": err.seq})

    def shutdown(self, code: int, reason: str) -> None:
        """Close after the messages already queued (the error explaining why goes out first)."""
        if not self.closed:
            self.closed = True
            while True:
                try:
                    self._queue.put_nowait(("close", code, reason))
                    return
                except asyncio.QueueFull:
                    self._queue.get_nowait()
                    self._queue.task_done()

    async def writer(self) -> None:
        """The one task that sends: drains the queue in order until a close is queued."""
        while True:
            item = await self._queue.get()
            try:
                if isinstance(item, tuple):
                    await self.close(item[1], item[2])
                    return
                await self.send(item)
            finally:
                self._queue.task_done()

    async def flush(self) -> None:
        """Wait until everything queued has been handed to `send` (tests)."""
        await self._queue.join()

    # -- inbound -------------------------------------------------------------------------------------
    async def receive(self, raw: str | bytes) -> None:
        """Handle one WebSocket message; errors are reported, fatal ones close the connection."""
        if self.closed:
            return
        from gateway.handlers import HANDLERS

        self.binary = isinstance(raw, bytes)
        seq = None
        try:
            if len(raw) > MAX_MESSAGE_BYTES:
                raise ProtocolError("message_too_big", f"message of {len(raw)} bytes exceeds {MAX_MESSAGE_BYTES}",
                                    seq=codec.peek_seq(raw[:256]), close_code=CLOSE_TOO_BIG)
            if self.flow.active and self.hello is not None and self.flow.drop(self, raw):
                return  # too old to keep: dropped and reported (gateway/flow.py)
            try:
                message = codec.decode(raw)
            except Exception:
                seq = codec.peek_seq(raw)
                raise
            seq, self.behind = getattr(message, "seq", None), True
            if self.hello is None and message.type != "hello":
                raise ProtocolError("hello_required", f"send hello first (got {message.type})", seq=seq,
                                    close_code=CLOSE_POLICY)
            await HANDLERS[message.type](self, message)
        except Exception as exc:  # noqa: BLE001 - every failure becomes one error reply
            self._fail(from_exception(exc, seq))
        if self.behind and not self._queue.empty():  # the writer sends it now, not after the frames buffered
            await asyncio.sleep(0)  # behind it (a fresh frame has none: the reader waits, and the writer runs, anyway)

    def _fail(self, err: ProtocolError) -> None:
        self.error(err)
        if err.close_code is not None:
            self.shutdown(err.close_code, err.message[:120])
        elif not self.error_budget.spend(self.clock() / 1e9):
            self.shutdown(CLOSE_POLICY, "too many errors")

    async def settled(self) -> None:
        """Wait until every episode this connection ended is committed (or reported as failed)."""
        if self.saving is not None:
            await asyncio.shield(self.saving)

    async def disconnected(self) -> None:
        """The socket is gone: an episode in progress is kept, marked aborted, and committed before return."""
        if self.episode is not None:
            from gateway.handlers import finish_episode

            await finish_episode(self, status="aborted")
        await self.settled()
