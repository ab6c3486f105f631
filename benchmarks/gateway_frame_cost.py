"""The gateway's per-frame CPU in one process, beside the floor's per-frame work on the same frames.

No sockets: the peer of benchmarks/gateway_load.py's end-to-end figure, steadier on a shared machine.
Both sides get the same msgpack two-hand frames (openxr26, 90 Hz capture times):

- floor: what benchmarks/floor_server.py does per frame: `msgpack.unpackb` and, every third frame,
  an ack packed with `msgpack.packb`;
- gateway: `Connection.receive` of a record-only episode (strict decode, arrays, every protocol check,
  recording, the ack through the outbound queue and its writer task).

Rounds alternate floor and gateway; the line printed has the median of each and their ratio.

    .venv/bin/python benchmarks/gateway_frame_cost.py [--frames 3000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import asyncio
import copy
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import msgpack

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

if TYPE_CHECKING:
    from gateway.connection import Connection

YIELD_EVERY = 100  # frames between yields to the loop (the writer task sends the queued acks then)


def _frames(n: int, first_seq: int, t0_ns: int) -> list[bytes]:
    import numpy as np

    from gateway.hand_model import hand_rows

    rows = hand_rows(np.array([0.1, -0.2, -0.4]), np.array([0.0, 0.0, 0.0, 1.0]), 0.3, 0.5)
    hand = {"joints": [{"p": r[:3].tolist(), "q": r[3:7].tolist(), "r": float(r[7])}
                       for r in rows]}
    frame = {"type": "hand_frame", "seq": 0, "t_client_ns": 0, "hands": {"right": hand, "left": copy.deepcopy(hand)}}
    out = []
    for i in range(first_seq, first_seq + n):
        frame["seq"], frame["t_client_ns"] = i, t0_ns + i * 11_111_111
        out.append(msgpack.packb(frame))
    return out


async def _floor(raws: list[bytes]) -> float:
    """CPU seconds of the floor's work on `raws`."""
    c0 = time.process_time()
    for i, raw in enumerate(raws):
        msg = msgpack.unpackb(raw)
        if i % 3 == 2:
            msgpack.packb({"type": "ack", "last_seq": msg["seq"], "t_server_ns": time.time_ns()})
        if i % YIELD_EVERY == 0:
            await asyncio.sleep(0)
    return time.process_time() - c0


async def _gateway(conn: object, raws: list[bytes]) -> float:
    """CPU seconds of `conn.receive` on `raws` (acks sent by its writer task in between)."""
    c0 = time.process_time()
    for i, raw in enumerate(raws):
        await conn.receive(raw)
        if i % YIELD_EVERY == 0:
            await asyncio.sleep(0)
    await conn.flush()
    return time.process_time() - c0


async def record_only_connection(clock: Callable[[], int] = time.time_ns) -> tuple[Connection, asyncio.Task]:
    """A `Connection` with no socket, in a record-only episode, and its writer task (acks go nowhere)."""
    from gateway.connection import Connection

    async def send(data: str | bytes) -> None:
        pass

    async def close(code: int, reason: str) -> None:
        pass

    async def authenticate(token: str | None) -> str:
        return "bench"

    conn = Connection(send=send, close=close, authenticate=authenticate, clock=clock)
    writer = asyncio.get_running_loop().create_task(conn.writer())
    await conn.receive(msgpack.packb({"type": "hello", "protocol": "1.0", "device": "bench", "joint_set": "openxr26",
                                      "frame": "openxr", "rate_hz": 90}))
    await conn.receive(msgpack.packb({"type": "start_episode", "dataset": "bench", "task": "bottle",
                                      "control": "none"}))
    return conn, writer


async def _measure(frames: int, rounds: int) -> dict:
    conn, writer = await record_only_connection()
    t0 = time.time_ns()
    floor, gateway = [], []
    for r in range(rounds):
        raws = _frames(frames, r * frames, t0)
        floor.append(await _floor(raws))
        gateway.append(await _gateway(conn, raws))
    assert conn.episode.recorder.num_frames == frames * rounds and not conn.closed
    writer.cancel()
    floor_us, gateway_us = (1e6 * statistics.median(x) / frames for x in (floor, gateway))
    return {"frames": frames, "rounds": rounds, "floor_us_per_frame": round(floor_us, 1),
            "gateway_us_per_frame": round(gateway_us, 1), "ratio": round(gateway_us / floor_us, 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=3000, help="Frames per round.")
    ap.add_argument("--rounds", type=int, default=5, help="Alternating floor/gateway rounds (medians reported).")
    args = ap.parse_args()
    print(json.dumps(asyncio.run(_measure(args.frames, args.rounds))))


if __name__ == "__main__":
    main()
