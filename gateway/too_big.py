"""The `message_too_big` error before websockets' own 1009 close, for messages over the socket's max_size.

websockets reads a frame's length from its header and fails the connection (close 1009) before the
payload arrives, so no handler ever sees the message. Its sans-I/O protocol does this in `fail()`, in
the same event-loop callback that then flushes the close frame: sending the error frame there puts it
on the wire just before the close, which RFC 6455 allows (data frames may precede the close frame).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from websockets.asyncio.server import ServerConnection
from websockets.frames import CloseCode, Frame, Opcode
from websockets.protocol import OPEN
from websockets.server import ServerProtocol

from gateway import codec


class _TooBigProtocol(ServerProtocol):
    """websockets' server protocol, sending an `error` frame when it fails a connection with 1009."""

    limit: int = 0
    binary: Callable[[], bool] = staticmethod(lambda: False)  # encode like the client's latest message

    def fail(self, code: CloseCode | int, reason: str = "") -> None:
        if code == CloseCode.MESSAGE_TOO_BIG and self.state is OPEN:
            data = codec.encode({"type": "error", "code": "message_too_big", "seq": None,
                                 "message": f"message over {self.limit} bytes ({reason})"}, self.binary())
            if isinstance(data, str):
                self.send_frame(Frame(Opcode.TEXT, data.encode()))
            else:
                self.send_frame(Frame(Opcode.BINARY, data))
        super().fail(code, reason)


def too_big_connection(limit: int) -> type[ServerConnection]:
    """A `create_connection` for `websockets.serve` whose connections report oversized messages first."""

    class TooBigConnection(ServerConnection):
        def __init__(self, protocol: ServerProtocol, *args: Any, **kwargs: Any) -> None:
            protocol.__class__ = _TooBigProtocol  # same state, one overridden method
            protocol.limit = limit
            super().__init__(protocol, *args, **kwargs)

    return TooBigConnection


def encode_like(ws: ServerConnection, binary: Callable[[], bool]) -> None:
    """Encode the too-big error of `ws` as `binary()` says (the connection's current client encoding)."""
    if isinstance(ws.protocol, _TooBigProtocol):
        ws.protocol.binary = binary
