"""A fake robot endpoint speaking the robot protocol, for API and browser tests."""

from __future__ import annotations

import base64
import hashlib
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from websockets.sync.server import ServerConnection, serve


class FakeRobot:
    """Accepts `token`, checks sha256 on load_policy, succeeds on every other episode."""

    def __init__(self, token: str = "robot-secret") -> None:
        self.token = token
        self.loaded: list[str] = []
        self.url = ""

    def handle(self, ws: ServerConnection) -> None:
        auth = json.loads(ws.recv())
        if auth.get("type") != "auth" or auth.get("token") != self.token:
            ws.send(json.dumps({"type": "auth_invalid", "message": "bad token"}))
            return
        ws.send(json.dumps({"type": "auth_ok"}))
        for raw in ws:
            msg = json.loads(raw)
            reply: dict[str, object] = {"type": "result", "id": msg.get("id"), "ok": True}
            if msg["type"] == "load_policy":
                weights = base64.b64decode(msg["weights_b64"])
                if hashlib.sha256(weights).hexdigest() != msg["sha256"]:
                    reply = {"type": "error", "id": msg["id"], "error": {"code": "bad_sha256", "message": "sha256"}}
                else:
                    self.loaded.append(msg["sha256"])
            elif msg["type"] == "run_episodes":
                successes = 0
                for i in range(msg["n"]):
                    success = i % 2 == 0
                    successes += success
                    ws.send(json.dumps({"type": "episode", "id": msg["id"], "index": i, "success": success}))
                reply.update(episodes=msg["n"], successes=successes)
            elif msg["type"] == "status":
                reply.update(state="ready" if self.loaded else "idle", policy_sha256=self.loaded[-1:] or None)
            ws.send(json.dumps(reply))


@contextmanager
def fake_robot(token: str = "robot-secret") -> Iterator[FakeRobot]:
    """Serve a FakeRobot on a free local port for the duration of the block."""
    robot = FakeRobot(token)
    with serve(robot.handle, "127.0.0.1", 0) as server:
        port = server.socket.getsockname()[1]
        robot.url = f"ws://127.0.0.1:{port}/v1/robot"
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            yield robot
        finally:
            server.shutdown()
            thread.join(timeout=5)
