"""Errors that only a real socket shows: oversized messages and a missing hello, on both endpoints."""

from __future__ import annotations

import asyncio
import json
import socket
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path

import msgpack
import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from gateway.calibration_store import CalibrationStore
from gateway.protocol import MAX_MESSAGE_BYTES
from gateway.server import SOCKET_MAX_BYTES, serve_gateway
from tests.gateway.helpers import hello


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@asynccontextmanager
async def gateway(tmp_path: Path) -> AsyncIterator[str]:
    stop, port = asyncio.Event(), _free_port()
    task = asyncio.create_task(serve_gateway("127.0.0.1", port, CalibrationStore(tmp_path / "cal.json"), stop))
    for _ in range(100):
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.1):
                break
        except OSError:
            await asyncio.sleep(0.05)
    try:
        yield f"ws://127.0.0.1:{port}/v1/teleop"
    finally:
        stop.set()
        await task


async def _replies_until_close(ws, decode: Callable = json.loads) -> tuple[list[dict], int | None]:  # noqa: ANN001
    replies = []
    try:
        while True:
            replies.append(decode(await asyncio.wait_for(ws.recv(), 10)))
    except ConnectionClosed:
        return replies, ws.close_code


@pytest.mark.parametrize("size", [SOCKET_MAX_BYTES - 1000, SOCKET_MAX_BYTES + 1, 4 * SOCKET_MAX_BYTES])
def test_oversized_json_message_gets_message_too_big_then_1009(dexlab_env, tmp_path: Path, size: int) -> None:  # noqa: ANN001
    assert size > MAX_MESSAGE_BYTES

    async def scenario() -> None:
        async with gateway(tmp_path) as url, connect(url, max_size=None) as ws:
            await ws.send(json.dumps({"type": "ping", "pad": "x" * size}))
            replies, code = await _replies_until_close(ws)
            assert [r["code"] for r in replies] == ["message_too_big"] and code == 1009, (replies, code)

    asyncio.run(scenario())


def test_oversized_msgpack_message_is_answered_in_msgpack(dexlab_env, make_token, tmp_path: Path) -> None:  # noqa: ANN001
    async def scenario() -> None:
        async with gateway(tmp_path) as url, connect(url, max_size=None) as ws:
            await ws.send(msgpack.packb(hello(token=make_token("write"))))
            assert msgpack.unpackb(await ws.recv())["type"] == "welcome"
            await ws.send(msgpack.packb({"type": "ping", "pad": b"x" * (2 * SOCKET_MAX_BYTES)}))
            replies, code = await _replies_until_close(ws, msgpack.unpackb)
            assert [r["code"] for r in replies] == ["message_too_big"] and code == 1009, (replies, code)

    asyncio.run(scenario())


def test_connection_without_hello_gets_hello_required_then_1008(dexlab_env, tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    from backend.config import get_settings

    monkeypatch.setenv("DEXLAB_HELLO_TIMEOUT", "0.3")
    get_settings.cache_clear()

    async def scenario() -> None:
        async with gateway(tmp_path) as url, connect(url) as ws:
            replies, code = await _replies_until_close(ws)
            assert [r["code"] for r in replies] == ["hello_required"] and code == 1008, (replies, code)

    try:
        asyncio.run(scenario())
    finally:
        get_settings.cache_clear()


def test_robot_endpoint_without_hello_gets_hello_required_then_1008(dexlab_env, monkeypatch) -> None:  # noqa: ANN001
    from backend.config import get_settings
    from worker.robot.server import serve_robot

    monkeypatch.setenv("DEXLAB_HELLO_TIMEOUT", "0.3")
    get_settings.cache_clear()

    async def scenario() -> None:
        stop, port = asyncio.Event(), _free_port()
        server = asyncio.create_task(serve_robot("127.0.0.1", port, "bottle", stop))
        try:
            for _ in range(200):
                try:
                    async with connect(f"ws://127.0.0.1:{port}/v1/robot") as ws:
                        replies, code = await _replies_until_close(ws)
                    break
                except OSError:
                    await asyncio.sleep(0.05)
            assert [r["code"] for r in replies] == ["hello_required"] and code == 1008, (replies, code)
        finally:
            stop.set()
            await server

    try:
        asyncio.run(scenario())
    finally:
        get_settings.cache_clear()


@pytest.mark.parametrize("via", ["hello", "header"])
@pytest.mark.parametrize("problem", ["expired", "revoked"])
def test_expired_or_revoked_token_is_unauthorized_saying_why(dexlab_env, via: str, problem: str) -> None:  # noqa: ANN001
    from datetime import timedelta

    from backend.db.base import utcnow
    from backend.db.engine import session_scope
    from backend.db.models import Scope
    from backend.security import create_token, revoke_token
    from gateway.server import authenticate_token
    from tests.gateway.helpers import Harness

    with session_scope() as session:
        expires_at = utcnow() - timedelta(seconds=1) if problem == "expired" else None
        row, raw = create_token(session, scope=Scope.write, expires_at=expires_at)
        if problem == "revoked":
            revoke_token(session, token_id=row.id)

    async def scenario() -> None:
        h = Harness(header_token=raw if via == "header" else None, authenticate=authenticate_token)
        replies = await h.feed(hello(token=raw if via == "hello" else None))
        assert [(m["type"], m.get("code")) for m in replies] == [("error", "unauthorized")], replies
        assert problem in replies[0]["message"] and raw not in replies[0]["message"]
        assert h.closed is not None and h.closed[0] == 1008

    asyncio.run(scenario())


def test_token_revoked_mid_session_gets_no_new_episode(dexlab_env) -> None:  # noqa: ANN001
    """The token is checked again at every start_episode: revoking a leaked one ends its live sessions too."""
    from backend.db.engine import session_scope
    from backend.db.models import Scope
    from backend.security import create_token, revoke_token
    from gateway.server import authenticate_token
    from tests.gateway.helpers import Harness

    with session_scope() as session:
        row, raw = create_token(session, scope=Scope.write)
    start = {"type": "start_episode", "dataset": "rev", "task": "bottle", "control": "none"}

    async def scenario() -> None:
        h = Harness(authenticate=authenticate_token)
        await h.feed(hello(token=raw), start)
        saved = await h.feed({"type": "end_episode"})
        assert saved[-1]["type"] == "episode_saved" and h.closed is None
        with session_scope() as session:
            revoke_token(session, token_id=row.id)
        replies = await h.feed(start)
        assert [(m["type"], m.get("code")) for m in replies] == [("error", "unauthorized")], replies
        assert "revoked" in replies[0]["message"] and h.closed[0] == 1008 and h.conn.episode is None

    asyncio.run(scenario())
