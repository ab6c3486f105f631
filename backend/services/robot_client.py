"""Client of the robot endpoint protocol (WebSocket, JSON messages with a `type`).

Session: connect to the robot's URL (bearer token in the `Authorization` header), send
`{"type": "auth", "token"}` and wait for `auth_ok`; then requests carry an `id` and the robot answers
with a message of the same `id` (an `error` type, or `"ok": false`, is a failure). `run_episodes` may
stream `episode` messages (`{"success": bool, ...}`) before its final answer.

Requests: `load_policy {weights_b64, config, sha256}`, `run_episodes {n, seed}`, `status {}`.
"""

from __future__ import annotations

import base64
import hashlib
import itertools
import json
from collections.abc import Callable
from contextlib import ExitStack
from typing import Any

from websockets.exceptions import WebSocketException
from websockets.sync.client import ClientConnection, connect

EpisodeCallback = Callable[[dict[str, Any]], None]


class RobotError(Exception):
    """The robot refused a request, answered nonsense, or could not be reached."""


class RobotClient:
    """One authenticated connection to a robot endpoint; use as a context manager."""

    def __init__(self, url: str, token: str = "", *, timeout: float = 10.0) -> None:
        self.url, self.token, self.timeout = url, token, timeout
        self._ws: ClientConnection | None = None
        self._stack = ExitStack()
        self._ids = itertools.count(1)

    def __enter__(self) -> RobotClient:
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        try:
            self._ws = self._stack.enter_context(connect(self.url, additional_headers=headers,
                                                         open_timeout=self.timeout, max_size=64 * 2**20))
            self._send({"type": "auth", "token": self.token})
            while True:
                reply = self._recv(self.timeout)
                kind = reply.get("type")
                if kind == "auth_ok":
                    return self
                if kind in ("auth_invalid", "error"):
                    raise RobotError(f"robot refused the token: {reply.get('message', kind)}")
        except (OSError, TimeoutError, WebSocketException) as exc:
            self.close()
            raise RobotError(f"cannot reach robot at {self.url}: {exc}") from exc
        except RobotError:
            self.close()
            raise

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection (idempotent)."""
        self._ws = None
        self._stack.close()

    def load_policy(self, weights: bytes, config: dict[str, Any]) -> dict[str, Any]:
        """Send a policy; the robot checks the sha256 and loads it without unpickling."""
        return self.request("load_policy", {"weights_b64": base64.b64encode(weights).decode("ascii"),
                                            "config": config, "sha256": hashlib.sha256(weights).hexdigest()},
                            timeout=max(self.timeout, 60.0))

    def run_episodes(self, n: int, seed: int = 0, on_episode: EpisodeCallback | None = None,
                     episode_timeout: float = 120.0) -> dict[str, Any]:
        """Run `n` seeded episodes with the loaded policy; `on_episode` sees each streamed episode."""
        return self.request("run_episodes", {"n": n, "seed": seed}, timeout=episode_timeout,
                            on_event=on_episode)

    def status(self) -> dict[str, Any]:
        """The robot's state (loaded policy, busy, counters)."""
        return self.request("status", {})

    def request(self, kind: str, body: dict[str, Any], *, timeout: float | None = None,
                on_event: EpisodeCallback | None = None) -> dict[str, Any]:
        """Send one request and wait for its answer (`timeout` applies between messages)."""
        request_id = next(self._ids)
        try:
            self._send({"type": kind, "id": request_id, **body})
            while True:
                reply = self._recv(timeout or self.timeout)
                if reply.get("type") == "episode" and on_event is not None:
                    on_event(reply)
                    continue
                if reply.get("id") != request_id:
                    continue
                if reply.get("type") == "error" or reply.get("ok") is False:
                    error = reply.get("error")
                    message = error.get("message") if isinstance(error, dict) else error or reply.get("message")
                    raise RobotError(f"robot refused {kind}: {message or 'error'}")
                return reply
        except (OSError, TimeoutError, WebSocketException) as exc:
            raise RobotError(f"robot connection lost during {kind}: {exc}") from exc

    def _send(self, message: dict[str, Any]) -> None:
        assert self._ws is not None
        self._ws.send(json.dumps(message))

    def _recv(self, timeout: float) -> dict[str, Any]:
        assert self._ws is not None
        raw = self._ws.recv(timeout=timeout)
        try:
            message = json.loads(raw)
        except (TypeError, ValueError) as exc:
            raise RobotError("robot sent a message that is not JSON") from exc
        if not isinstance(message, dict):
            raise RobotError("robot sent a message that is not an object")
        return message
