"""`dexlab robot`: the simulated robot at ws://HOST:PORT/v1/robot, token-authenticated like the gateway.

One robot per server. A `reset` starts streaming `robot_state` at the control rate to the client that
sent it (applying its latest `command`, holding after 0.5 s without one) until the episode ends or `stop`.
"""

from __future__ import annotations

import asyncio
import signal
from collections.abc import Awaitable, Callable
from typing import Any

from pydantic import ValidationError
from websockets.asyncio.server import ServerConnection, serve

from gateway import codec
from gateway.errors import CLOSE_POLICY, CLOSE_TOO_BIG, CLOSE_UNSUPPORTED, ProtocolError, from_exception
from gateway.protocol import PROTOCOL_VERSION
from gateway.server import authenticate_token, bearer_token, pump, socket_sender
from gateway.too_big import too_big_connection
from worker.robot.protocol import MAX_MESSAGE_BYTES, PATH, ROBOT_ADAPTER
from worker.robot.sim_robot import NoPolicy, SimRobot

OUTBOUND_QUEUE = 1024


class RobotServer:
    """The robot, its lock (one command at a time) and the streaming loop."""

    def __init__(self, robot: SimRobot) -> None:
        self.robot = robot
        self.lock = asyncio.Lock()
        self.stream_to: RobotConnection | None = None
        self.stream_task: asyncio.Task[None] | None = None
        self.running_eval = False

    async def call(self, fn: Callable[..., Any], *args: Any) -> Any:
        async with self.lock:
            return await asyncio.to_thread(fn, *args)

    def start_stream(self, conn: RobotConnection) -> None:
        self.stream_to = conn
        if self.stream_task is None or self.stream_task.done():
            self.stream_task = asyncio.create_task(self._stream())

    async def _stream(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.robot.control_hz
        next_t = loop.time() + period
        while self.stream_to is not None and not self.robot.done:
            await asyncio.sleep(max(0.0, next_t - loop.time()))
            next_t += period
            if self.stream_to is None:
                break
            self.stream_to.emit(await self.call(self.robot.tick))
        self.stream_to = None


class RobotConnection:
    """One client: auth, dispatch by type, bounded outbound queue drained by `writer`."""

    def __init__(self, server: RobotServer, send: Callable[[str | bytes], Awaitable[None]],
                 close: Callable[[int, str], Awaitable[None]], header_token: str | None) -> None:
        self.server, self.send, self.close, self.header_token = server, send, close, header_token
        self.authed, self.closed, self.binary = False, False, False
        self.queue: asyncio.Queue[Any] = asyncio.Queue(OUTBOUND_QUEUE)
        self.handlers: dict[str, Callable[[Any], Awaitable[None]]] = {
            "hello": self.hello, "reset": self.reset, "command": self.command, "stop": self.stop,
            "load_policy": self.load_policy, "run_episodes": self.run_episodes, "status": self.status,
            "ping": self.ping}

    def emit(self, message: dict[str, Any]) -> None:
        if self.closed:
            return
        try:
            self.queue.put_nowait(codec.encode(message, self.binary))
        except asyncio.QueueFull:
            self.shutdown(CLOSE_POLICY, "outbound queue full: client too slow")

    def shutdown(self, code: int, reason: str) -> None:
        if not self.closed:
            self.closed = True
            if self.queue.full():
                self.queue.get_nowait()
            self.queue.put_nowait(("close", code, reason))

    async def writer(self) -> None:
        while True:
            item = await self.queue.get()
            if isinstance(item, tuple):
                await self.close(item[1], item[2])
                return
            await self.send(item)

    async def receive(self, raw: str | bytes) -> None:
        if self.closed:
            return
        self.binary = isinstance(raw, bytes)
        try:
            if len(raw) > MAX_MESSAGE_BYTES:
                raise ProtocolError("message_too_big", f"message exceeds {MAX_MESSAGE_BYTES} bytes",
                                    close_code=CLOSE_TOO_BIG)
            message = ROBOT_ADAPTER.validate_json(raw) if isinstance(raw, str) else ROBOT_ADAPTER.validate_python(
                codec.msgpack.unpackb(raw, raw=False))
            if not self.authed and message.type != "hello":
                raise ProtocolError("hello_required", "send hello first", close_code=CLOSE_POLICY)
            await self.handlers[message.type](message)
        except Exception as exc:  # noqa: BLE001 - every failure becomes one error reply
            err = from_exception(exc)
            if not isinstance(exc, ProtocolError | ValidationError):
                code = {PermissionError: "sha256_mismatch", NoPolicy: "no_policy"}.get(type(exc), "invalid_value")
                err = ProtocolError(code, f"{exc}"[:300] or type(exc).__name__)
            self.emit({"type": "error", "code": err.code, "message": err.message, "seq": None})
            if err.close_code is not None:
                self.shutdown(err.close_code, err.message[:120])

    async def hello(self, msg: Any) -> None:
        if msg.protocol.split(".")[0] != PROTOCOL_VERSION.split(".")[0]:
            raise ProtocolError("unsupported_version", f"protocol {msg.protocol!r} not supported",
                                close_code=CLOSE_UNSUPPORTED)
        if await authenticate_token(self.header_token or msg.token) is None:
            raise ProtocolError("unauthorized", "missing or invalid token (write scope required)",
                                close_code=CLOSE_POLICY)
        self.authed = True
        r = self.server.robot
        self.emit({"type": "welcome", "protocol": PROTOCOL_VERSION, "task": r.task, "control_hz": r.control_hz,
                   "obs_dim": 20, "action_dim": 8, "heartbeat_timeout_s": 0.5})

    async def reset(self, msg: Any) -> None:
        self._idle()
        self.emit(await self.server.call(self.server.robot.reset, msg.seed))
        self.server.start_stream(self)

    async def command(self, msg: Any) -> None:
        self.server.robot.set_command(msg.action)

    async def stop(self, msg: Any) -> None:
        self.server.stream_to = None
        self.emit(await self.status(None, send=False))

    async def load_policy(self, msg: Any) -> None:
        self._idle()
        sha = await self.server.call(self.server.robot.load_policy, msg.weights_b64, msg.config, msg.sha256)
        self.emit({"type": "policy_loaded", "ok": True, "sha256": sha})

    async def run_episodes(self, msg: Any) -> None:
        self._idle()
        loop = asyncio.get_running_loop()
        self.server.running_eval = True
        try:
            summary = await self.server.call(self.server.robot.run_episodes, msg.n, msg.seed,
                                             lambda result: loop.call_soon_threadsafe(self.emit, result))
        finally:
            self.server.running_eval = False
        self.emit(summary)

    async def status(self, msg: Any, send: bool = True) -> dict[str, Any]:
        r = self.server.robot
        status = {"type": "status", "task": r.task, "policy_sha256": r.policy_sha, "step": r.step_index,
                  "streaming": self.server.stream_to is not None, "evaluating": self.server.running_eval,
                  "done": r.done}
        if send:
            self.emit(status)
        return status

    async def ping(self, msg: Any) -> None:
        import time

        self.emit({"type": "pong", "t_client_ns": msg.t_client_ns, "t_server_ns": time.time_ns()})

    def _idle(self) -> None:
        if self.server.running_eval:
            raise ProtocolError("busy", "the robot is running evaluation episodes")
        self.server.stream_to = None


async def handle_socket(ws: ServerConnection, server: RobotServer) -> None:
    """Run one client of the robot endpoint; it stops receiving robot state when it goes away."""
    conn = RobotConnection(server, socket_sender(ws), lambda code, reason: ws.close(code, reason),
                           bearer_token(ws.request.headers.get("Authorization")))

    async def cleanup() -> None:
        if server.stream_to is conn:
            server.stream_to = None

    await pump(ws, conn, cleanup)


async def serve_robot(host: str, port: int, task: str, stop: asyncio.Event) -> None:
    robot = await asyncio.to_thread(SimRobot, task)
    server = RobotServer(robot)

    def reject(connection: ServerConnection, request: Any) -> Any:
        if request.path.split("?")[0] != PATH:
            return connection.respond(404, f"unknown path; the robot protocol is at {PATH}\n")
        return None

    try:
        async with serve(lambda ws: handle_socket(ws, server), host, port, process_request=reject,
                         max_size=MAX_MESSAGE_BYTES, create_connection=too_big_connection(MAX_MESSAGE_BYTES),
                         compression=None):
            await stop.wait()
    finally:
        robot.close()


def run(host: str, port: int, task: str) -> int:
    """Serve until SIGTERM/SIGINT; returns 0."""
    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        print(f"robot ({task}) listening on ws://{host}:{port}{PATH}", flush=True)
        await serve_robot(host, port, task, stop)

    asyncio.run(main())
    return 0
