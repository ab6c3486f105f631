"""Client of the robot endpoint protocol v1 (docs/protocol.md §2), as served by `worker/robot`.

Session: connect to the robot's URL with the token in the `Authorization: Bearer` header, send
`hello {protocol, client, token}` and wait for `welcome {protocol, task, control_hz, obs_dim, action_dim}`.
Messages carry no request id: the robot answers requests in order, so one connection runs one request
at a time and each request waits for the message types that answer it (or an `error {code, message}`).

- `load_policy {weights_b64, config, sha256}` -> `policy_loaded {ok, sha256}`
- `run_episodes {n, seed}` -> one `episode_result {index, seed, success, collision, return, steps}` per
  episode, then `run_summary {n, seed, policy_sha256, successes, success_rate, mean_return, mean_steps}`
- `status` -> `status {task, policy_sha256, step, streaming, evaluating, done}`
"""

from __future__ import annotations

import base64
import hashlib
import json
from collections.abc import Callable
from contextlib import ExitStack
from typing import Any

from websockets.exceptions import ConnectionClosed, WebSocketException
from websockets.sync.client import ClientConnection, connect

PROTOCOL_VERSION = "1.0"
CLIENT_NAME = "dexlab-api"
MAX_MESSAGE_BYTES = 32 * 2**20  # load_policy carries base64 weights; the robot refuses larger messages

EpisodeCallback = Callable[[dict[str, Any]], None]


class RobotError(Exception):
    """The robot refused a request (`code` is its error code), answered nonsense, or could not be reached."""

    def __init__(self, message: str, code: str | None = None) -> None:
        super().__init__(message)
        self.code = code


class RobotClient:
    """One authenticated connection to a robot endpoint; use as a context manager."""

    def __init__(self, url: str, token: str = "", *, timeout: float = 10.0) -> None:
        self.url, self.token, self.timeout = url, token, timeout
        self.welcome: dict[str, Any] = {}
        self._ws: ClientConnection | None = None
        self._stack = ExitStack()

    def __enter__(self) -> RobotClient:
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        try:
            self._ws = self._stack.enter_context(connect(self.url, additional_headers=headers,
                                                         open_timeout=self.timeout, max_size=2 * MAX_MESSAGE_BYTES,
                                                         compression=None))
        except (OSError, TimeoutError, WebSocketException) as exc:
            self.close()
            raise RobotError(f"cannot reach robot at {self.url}: {exc}") from exc
        try:
            hello: dict[str, Any] = {"type": "hello", "protocol": PROTOCOL_VERSION, "client": CLIENT_NAME}
            if self.token:
                hello["token"] = self.token
            self.welcome = self._request("hello", hello, answers=("welcome",))
            if str(self.welcome.get("protocol", "")).split(".")[0] != PROTOCOL_VERSION.split(".")[0]:
                raise RobotError(f"robot speaks protocol {self.welcome.get('protocol')!r}, "
                                 f"expected {PROTOCOL_VERSION}", "unsupported_version")
        except RobotError as exc:
            self.close()
            if exc.code == "unauthorized":
                raise RobotError(f"robot refused the token: {exc}", exc.code) from None
            raise
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @property
    def task(self) -> str | None:
        """The task the robot announced in `welcome`."""
        return self.welcome.get("task")

    def close(self) -> None:
        """Close the connection (idempotent)."""
        self._ws = None
        self._stack.close()

    def load_policy(self, weights: bytes, config: dict[str, Any], sha256: str | None = None) -> dict[str, Any]:
        """Send a policy; the robot checks `sha256` (default: the hash of `weights`) before loading it."""
        sha256 = sha256 or hashlib.sha256(weights).hexdigest()
        reply = self._request("load_policy", {"type": "load_policy", "sha256": sha256, "config": config,
                                              "weights_b64": base64.b64encode(weights).decode("ascii")},
                              answers=("policy_loaded",), timeout=max(self.timeout, 60.0))
        if reply.get("ok") is not True or reply.get("sha256") != sha256:
            raise RobotError(f"robot did not confirm policy {sha256[:12]}: {reply}", "invalid_reply")
        return reply

    def run_episodes(self, n: int, seed: int = 0, on_episode: EpisodeCallback | None = None,
                     episode_timeout: float = 120.0) -> dict[str, Any]:
        """Run `n` episodes (seeds seed..seed+n-1) with the loaded policy; returns the `run_summary`.

        `on_episode` sees each `episode_result` as it arrives; `episode_timeout` bounds the wait for each.
        """
        return self._request("run_episodes", {"type": "run_episodes", "n": n, "seed": seed},
                             answers=("run_summary",), timeout=episode_timeout,
                             events={"episode_result": on_episode} if on_episode else None)

    def status(self) -> dict[str, Any]:
        """The robot's `status`: task, loaded policy's sha256, step, streaming, evaluating, done."""
        return self._request("status", {"type": "status"}, answers=("status",))

    def _request(self, kind: str, message: dict[str, Any], *, answers: tuple[str, ...],
                 timeout: float | None = None,
                 events: dict[str, EpisodeCallback] | None = None) -> dict[str, Any]:
        """Send `message` and wait for a message of an `answers` type (`timeout` applies between messages)."""
        try:
            self._send(message)
            while True:
                reply = self._recv(timeout or self.timeout)
                kind_of = reply.get("type")
                if kind_of in answers:
                    return reply
                if kind_of == "error":
                    code = str(reply.get("code") or "error")
                    raise RobotError(f"robot refused {kind}: {code}: {reply.get('message', '')}", code)
                if events and kind_of in events:
                    events[kind_of](reply)
                # anything else (robot_state, pong, ...) does not answer this request
        except ConnectionClosed as exc:
            reason = exc.rcvd.reason if exc.rcvd is not None and exc.rcvd.reason else str(exc)
            raise RobotError(f"robot closed the connection during {kind}: {reason}", "closed") from exc
        except (OSError, TimeoutError, WebSocketException) as exc:
            raise RobotError(f"robot connection lost during {kind}: {exc or type(exc).__name__}",
                             "connection") from exc

    def _send(self, message: dict[str, Any]) -> None:
        if self._ws is None:
            raise RobotError("not connected", "closed")
        self._ws.send(json.dumps(message))

    def _recv(self, timeout: float) -> dict[str, Any]:
        if self._ws is None:
            raise RobotError("not connected", "closed")
        raw = self._ws.recv(timeout=timeout)
        try:
            message = json.loads(raw)
        except (TypeError, ValueError) as exc:
            raise RobotError("robot sent a message that is not JSON", "invalid_reply") from exc
        if not isinstance(message, dict):
            raise RobotError("robot sent a message that is not an object", "invalid_reply")
        return message
