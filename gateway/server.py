"""`dexlab gateway`: serve the teleop protocol at ws://HOST:PORT/v1/teleop until SIGTERM/SIGINT."""

from __future__ import annotations

import asyncio
import gc
import signal

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from gateway.calibration_store import CalibrationStore
from gateway.connection import Connection
from gateway.errors import CLOSE_POLICY
from gateway.protocol import HELLO_TIMEOUT_S, MAX_MESSAGE_BYTES, PATH

SOCKET_MAX_BYTES = 4 * MAX_MESSAGE_BYTES  # larger frames are cut by websockets (1009); ours are checked in-protocol


def bearer_token(header: str | None) -> str | None:
    """The token of an `Authorization: Bearer <token>` header."""
    if not header:
        return None
    scheme, _, value = header.partition(" ")
    return value.strip() or None if scheme.lower() == "bearer" else None


async def authenticate_token(raw: str | None) -> str | None:
    """Operator name (or token name) for a valid write-scope token, else None (DB work off the loop)."""
    from backend.db.engine import session_scope
    from backend.db.models import Scope
    from backend.security import authenticate

    def check() -> str | None:
        with session_scope() as session:
            row = authenticate(session, raw, Scope.write)
            if row is None:
                return None
            return row.operator.name if row.operator is not None else (row.name or row.prefix)

    return await asyncio.to_thread(check) if raw else None


def _reject_path(connection: ServerConnection, request: Request) -> Response | None:
    if request.path.split("?")[0] != PATH:
        return connection.respond(404, f"unknown path; the teleop protocol is at {PATH}\n")
    return None


async def handle_socket(ws: ServerConnection, calibrations: CalibrationStore) -> None:
    """Run one client: reader loop here, writer task alongside; abort its episode when it goes away."""
    async def send(data: str | bytes) -> None:
        try:
            await ws.send(data)
        except ConnectionClosed:
            pass

    conn = Connection(send=send, close=lambda code, reason: ws.close(code, reason),
                      authenticate=authenticate_token, header_token=bearer_token(ws.request.headers.get("Authorization")),
                      calibrations=calibrations)
    writer = asyncio.create_task(conn.writer())
    try:
        first = await asyncio.wait_for(ws.recv(), HELLO_TIMEOUT_S)
        await conn.receive(first)
        async for raw in ws:
            await conn.receive(raw)
            if conn.closed:
                break
    except TimeoutError:
        conn.shutdown(CLOSE_POLICY, "no hello within the deadline")
    except ConnectionClosed:
        pass
    finally:
        await conn.disconnected()
        conn.shutdown(1000, "bye")
        try:
            await asyncio.wait_for(writer, 5)
        except TimeoutError:
            writer.cancel()


async def serve_gateway(host: str, port: int, calibrations: CalibrationStore, stop: asyncio.Event) -> None:
    async with serve(lambda ws: handle_socket(ws, calibrations), host, port, process_request=_reject_path,
                     max_size=SOCKET_MAX_BYTES, compression=None, ping_interval=20, ping_timeout=20):
        await stop.wait()


def run(host: str, port: int) -> int:
    """Serve until SIGTERM/SIGINT; episodes in progress are saved as aborted; returns 0."""
    from backend.config import get_settings

    calibrations = CalibrationStore(get_settings().data_dir / "calibrations.json")

    gc.freeze()  # startup objects (settings, models, numpy) are never scanned again by the collector

    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        print(f"gateway listening on ws://{host}:{port}{PATH}", flush=True)
        await serve_gateway(host, port, calibrations, stop)

    asyncio.run(main())
    return 0
