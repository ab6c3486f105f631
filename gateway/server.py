"""`dexlab gateway`: serve the teleop protocol at ws://HOST:PORT/v1/teleop until SIGTERM/SIGINT.

With `--workers N` (N > 1) the command is a supervisor: it starts N worker processes that each run
their own asyncio server on the same port (`SO_REUSEPORT`: the kernel spreads new connections over
them). A connection, and so its episode, lives in one worker; the workers share only the database and
the calibration file. SIGTERM/SIGINT to the supervisor stops every worker (episodes in progress are
saved as aborted) and it exits 0; if a worker dies, the supervisor stops the others and exits 1.
"""

from __future__ import annotations

import asyncio
import gc
import os
import signal
import subprocess
import sys
import time
from collections.abc import Awaitable, Callable
from typing import Any

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from gateway.calibration_store import CalibrationStore
from gateway.connection import Connection
from gateway.errors import CLOSE_POLICY, ProtocolError
from gateway.protocol import MAX_MESSAGE_BYTES, PATH
from gateway.too_big import encode_like, too_big_connection

SOCKET_MAX_BYTES = 4 * MAX_MESSAGE_BYTES  # up to this, checked in-protocol (the error has the seq); larger: too_big


def bearer_token(header: str | None) -> str | None:
    """The token of an `Authorization: Bearer <token>` header."""
    if not header:
        return None
    scheme, _, value = header.partition(" ")
    return value.strip() or None if scheme.lower() == "bearer" else None


async def authenticate_token(raw: str | None) -> str | None:
    """Operator name (or token name) for a valid write-scope token, None without a token (DB work off the loop).

    An unknown, revoked, expired or too weak token raises `unauthorized` saying which.
    """
    from backend.db.engine import session_scope
    from backend.db.models import Scope
    from backend.security import TokenRefused, check_token

    def check() -> str:
        with session_scope() as session:
            try:
                row = check_token(session, raw, Scope.write)
            except TokenRefused as refused:
                raise ProtocolError("unauthorized", f"{refused.message} (a write-scope token is required)",
                                    close_code=CLOSE_POLICY) from None
            return row.operator.name if row.operator is not None else (row.name or row.prefix)

    return await asyncio.to_thread(check) if raw else None


def _reject_path(connection: ServerConnection, request: Request) -> Response | None:
    if request.path.split("?")[0] != PATH:
        return connection.respond(404, f"unknown path; the teleop protocol is at {PATH}\n")
    return None


def socket_sender(ws: ServerConnection) -> Callable[[str | bytes], Awaitable[None]]:
    """A `send` for connection objects: writes to the socket, ignoring a socket that already closed."""
    async def send(data: str | bytes) -> None:
        try:
            await ws.send(data)
        except ConnectionClosed:
            pass

    return send


async def pump(ws: ServerConnection, conn: Any, cleanup: Callable[[], Awaitable[None]]) -> None:
    """Feed one socket's messages to `conn` (hello within the deadline), with its writer task alongside.

    `conn` has `writer()`, `receive(raw)`, `emit(message)`, `binary`, `closed` and `shutdown(code, reason)`
    (the gateway's and the robot endpoint's connections); `cleanup` runs when the client goes away, before
    the writer drains. A client silent for DEXLAB_HELLO_TIMEOUT seconds gets `hello_required`, then 1008.
    """
    from backend.config import get_settings

    timeout = get_settings().hello_timeout
    encode_like(ws, lambda: conn.binary)
    writer = asyncio.create_task(conn.writer())
    try:
        await conn.receive(await asyncio.wait_for(ws.recv(), timeout))
        async for raw in ws:
            await conn.receive(raw)
            if conn.closed:
                break
    except TimeoutError:
        conn.emit({"type": "error", "code": "hello_required", "seq": None,
                   "message": f"no hello within {timeout:g} s"})
        conn.shutdown(CLOSE_POLICY, "no hello within the deadline")
    except ConnectionClosed:
        pass
    finally:
        await cleanup()
        conn.shutdown(1000, "bye")
        try:
            await asyncio.wait_for(writer, 5)
        except TimeoutError:
            writer.cancel()


async def handle_socket(ws: ServerConnection, calibrations: CalibrationStore) -> None:
    """Run one client: reader loop here, writer task alongside; abort its episode when it goes away."""
    conn = Connection(send=socket_sender(ws), close=lambda code, reason: ws.close(code, reason),
                      authenticate=authenticate_token,
                      header_token=bearer_token(ws.request.headers.get("Authorization")),
                      calibrations=calibrations)
    await pump(ws, conn, conn.disconnected)


async def serve_gateway(host: str, port: int, calibrations: CalibrationStore, stop: asyncio.Event,
                        reuse_port: bool = False) -> None:
    from backend.config import get_settings
    from backend.tls import server_context

    async with serve(lambda ws: handle_socket(ws, calibrations), host, port, process_request=_reject_path,
                     max_size=SOCKET_MAX_BYTES, create_connection=too_big_connection(MAX_MESSAGE_BYTES),
                     compression=None, ping_interval=20, ping_timeout=20,
                     reuse_port=reuse_port or None, ssl=server_context(get_settings())):  # wss with DEXLAB_TLS_*
        await stop.wait()


def gateway_scheme() -> str:
    """`wss` when DEXLAB_TLS_CERT / DEXLAB_TLS_KEY are set, else `ws`."""
    from backend.config import get_settings

    return "wss" if get_settings().tls_cert else "ws"


def run(host: str, port: int, workers: int = 1) -> int:
    """Serve until SIGTERM/SIGINT; episodes in progress are saved as aborted; returns 0."""
    if workers > 1:
        return supervise(host, port, workers)
    return serve_forever(host, port)


def serve_forever(host: str, port: int, reuse_port: bool = False, announce: bool = True,
                  parent_pid: int | None = None) -> int:
    """One gateway process: its own event loop and server until SIGTERM/SIGINT; returns 0.

    A worker (`parent_pid` set) also stops when its supervisor is gone (killed without stopping it).
    """
    from backend.config import get_settings

    calibrations = CalibrationStore(get_settings().data_dir / "calibrations.json")

    gc.freeze()  # startup objects (settings, models, numpy) are never scanned again by the collector

    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()

        def on_signal(signum: int, frame: object) -> None:  # noqa: ARG001
            if not loop.is_closed():  # a signal after shutdown (the supervisor's, after the group's) is moot
                loop.call_soon_threadsafe(stop.set)

        # signal.signal rather than loop.add_signal_handler: asyncio resets the latter to SIG_DFL when the
        # loop closes, and a second SIGTERM then would kill a worker that already stopped cleanly.
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, on_signal)
        watcher = None if parent_pid is None else asyncio.create_task(_watch_parent(parent_pid, stop))
        await serve_gateway(host, port, calibrations, stop, reuse_port)
        if watcher is not None:
            watcher.cancel()

    if announce:
        print(f"gateway listening on {gateway_scheme()}://{host}:{port}{PATH}", flush=True)
    asyncio.run(main())
    if parent_pid is not None:  # a worker has stopped: the supervisor's SIGTERM may still come (Python's
        for sig in (signal.SIGTERM, signal.SIGINT):  # exit restores SIG_DFL for Python-level handlers)
            signal.signal(sig, signal.SIG_IGN)
    return 0


WORKER_STOP_TIMEOUT_S = 15.0


async def _watch_parent(parent_pid: int, stop: asyncio.Event) -> None:
    while os.getppid() == parent_pid:
        await asyncio.sleep(1.0)
    stop.set()


def _worker_command(host: str, port: int) -> list[str]:
    # A worker stopped while still importing has nothing to save: exit 0 at once rather than die of SIGTERM.
    return [sys.executable, "-c", "import signal, sys; "
            "[signal.signal(s, lambda *_: sys.exit(0)) for s in (signal.SIGTERM, signal.SIGINT)]; "
            "from gateway.server import serve_forever; "
            "sys.exit(serve_forever(sys.argv[1], int(sys.argv[2]), reuse_port=True, announce=False, "
            "parent_pid=int(sys.argv[3])))", host, str(port), str(os.getpid())]


def supervise(host: str, port: int, workers: int) -> int:
    """Run `workers` gateway processes on one port until SIGTERM/SIGINT (0) or until one of them dies (1)."""
    stopping = False

    def on_signal(signum: int, frame: object) -> None:  # noqa: ARG001
        nonlocal stopping
        stopping = True

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for _ in range(workers):
            procs.append(subprocess.Popen(_worker_command(host, port), env={**os.environ, "PYTHONUNBUFFERED": "1"}))
        print(f"gateway listening on {gateway_scheme()}://{host}:{port}{PATH} ({workers} worker processes: "
              f"{', '.join(str(p.pid) for p in procs)})", flush=True)
        while not stopping and all(p.poll() is None for p in procs):
            time.sleep(0.2)
        failed = not stopping
        if failed:
            dead = [p for p in procs if p.poll() is not None]
            print(f"gateway worker {dead[0].pid} exited with {dead[0].returncode}; stopping the others",
                  file=sys.stderr, flush=True)
    finally:
        codes = _stop_workers(procs)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if any(codes):
        print(f"gateway worker exit codes: {codes}", file=sys.stderr, flush=True)
    return 1 if failed or any(codes) else 0


def _stop_workers(procs: list[subprocess.Popen[bytes]]) -> list[int]:
    """SIGTERM every live worker, wait for all (SIGKILL after WORKER_STOP_TIMEOUT_S); their exit codes."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + WORKER_STOP_TIMEOUT_S
    for p in procs:
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return [p.returncode for p in procs]
