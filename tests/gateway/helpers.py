"""Drive a gateway `Connection` without a socket, and build valid hand frames."""

from __future__ import annotations

import asyncio
import json
from typing import Any

import msgpack
import numpy as np

from gateway.connection import Connection
from gateway.hand_model import hand_rows
from gateway.joints import from_openxr26

GOOD_TOKEN = "dxl_good"


async def _fake_auth(token: str | None) -> str | None:
    return "tester" if token == GOOD_TOKEN else None


class Harness:
    """A connection whose outbound messages and close code are captured."""

    def __init__(self, header_token: str | None = None, authenticate: Any = _fake_auth) -> None:
        self.sent: list[dict[str, Any]] = []
        self.closed: tuple[int, str] | None = None
        self.conn = Connection(send=self._send, close=self._close, authenticate=authenticate,
                               header_token=header_token)
        self._writer: asyncio.Task[None] | None = None

    async def _send(self, data: str | bytes) -> None:
        self.sent.append(json.loads(data) if isinstance(data, str) else msgpack.unpackb(data))

    async def _close(self, code: int, reason: str) -> None:
        self.closed = (code, reason)

    async def feed(self, *raws: str | bytes | dict) -> list[dict[str, Any]]:
        """Send raw frames (dicts are JSON-encoded); returns the messages sent back for them."""
        if self._writer is None:
            self._writer = asyncio.create_task(self.conn.writer())
        start = len(self.sent)
        for raw in raws:
            await self.conn.receive(json.dumps(raw) if isinstance(raw, dict) else raw)
        await asyncio.wait_for(self.conn.settled(), 30)  # episodes ended by these frames are committed
        await asyncio.wait_for(self.conn.flush(), 10)
        return self.sent[start:]

    def errors(self) -> list[str]:
        return [m["code"] for m in self.sent if m["type"] == "error"]


def hello(**over: Any) -> dict[str, Any]:
    return {"type": "hello", "protocol": "1.0", "device": "test-headset", "joint_set": "openxr26",
            "frame": "openxr", "rate_hz": 60, "token": GOOD_TOKEN, **over}


def joints(joint_set: str = "openxr26", closure: float = 0.3, palm: tuple[float, float, float] = (0.1, -0.2, -0.4)
           ) -> list[dict[str, Any]]:
    """A plausible right hand 0.4 m in front of the headset, in the given joint set (OpenXR frame)."""
    q = np.array([0.0, 0.0, 0.0, 1.0])
    rows = from_openxr26(joint_set, hand_rows(np.array(palm), q, closure, 0.5))
    return [{"p": r[:3].tolist(), "q": r[3:7].tolist(), "r": float(r[7])} for r in rows]


def frame(seq: int, t_ns: int | None = None, joint_set: str = "openxr26", **over: Any) -> dict[str, Any]:
    import time

    return {"type": "hand_frame", "seq": seq, "t_client_ns": t_ns or time.time_ns(),
            "hands": {"right": {"joints": joints(joint_set)}}, **over}


def clear_frame(seq: int) -> dict[str, Any]:
    """A right hand whose palm maps 0.3 m above the robot base: driving the robot toward it hits nothing."""
    return {**frame(seq), "hands": {"right": {"joints": joints(palm=(0.0, 0.3, -0.4))}}}


def run(coro: Any) -> Any:
    return asyncio.run(coro)
