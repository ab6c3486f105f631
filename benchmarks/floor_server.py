"""The WebSocket stack's own floor, the peer of benchmarks/gateway_load.py: a bare `websockets` server.

It speaks just enough of the teleop protocol for the load clients (hello, start_episode, end_episode
get their replies) and, for every `hand_frame`, only what no gateway can skip: the WebSocket framing,
the event loop, one msgpack decode, and an `ack` every third frame. No validation, no recording, no
outbound queue. Same server options as the gateway (no compression, same keepalive), and with
WORKERS > 1 the same layout (WORKERS processes on one port with SO_REUSEPORT under a parent that waits).

    .venv/bin/python benchmarks/floor_server.py PORT [WORKERS]
"""

from __future__ import annotations

import asyncio
import gc
import signal
import subprocess
import sys
import time

import msgpack
from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

ACK_EVERY = 3
REPLIES = {"hello": {"type": "welcome", "protocol": "1.0", "session_id": "floor", "server_time_ns": 0, "limits": {}},
           "start_episode": {"type": "episode_started", "dataset": "", "task": "", "seed": 0, "control": "none",
                             "control_hz": 0.0}}


async def _handle(ws: ServerConnection) -> None:
    frames = episodes = 0
    try:
        async for raw in ws:
            msg = msgpack.unpackb(raw)
            kind = msg.get("type")
            if kind == "hand_frame":
                frames += 1
                if frames % ACK_EVERY == 0:
                    await ws.send(msgpack.packb({"type": "ack", "last_seq": msg["seq"], "t_server_ns": time.time_ns()}))
            elif kind == "end_episode":
                episodes += 1
                await ws.send(msgpack.packb({"type": "episode_saved", "episode_id": -episodes, "steps": 0,
                                             "hand_frames": frames, "status": "complete", "label": "unlabelled"}))
                frames = 0
            elif kind in REPLIES:
                await ws.send(msgpack.packb(REPLIES[kind]))
    except ConnectionClosed:
        pass


async def _serve(port: int, reuse_port: bool) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    async with serve(_handle, "127.0.0.1", port, max_size=2**18, compression=None, ping_interval=20,
                     ping_timeout=20, reuse_port=reuse_port or None):
        await stop.wait()


def main() -> None:
    port, workers = int(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 1
    gc.freeze()  # as the gateway does
    if workers <= 1 or "--worker" in sys.argv:
        asyncio.run(_serve(port, reuse_port="--worker" in sys.argv))
        return
    procs = [subprocess.Popen([sys.executable, __file__, str(port), str(workers), "--worker"]) for _ in range(workers)]
    signal.signal(signal.SIGTERM, lambda *_: [p.terminate() for p in procs])
    for p in procs:
        p.wait()


if __name__ == "__main__":
    main()
