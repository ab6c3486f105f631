"""Real robot endpoints for tests.

- `sim_robot()`: the `worker/robot` server (SimRobot on PyBullet) in this process, on its own event loop.
- `robot_process()`: a `dexlab robot --task ...` subprocess.
- `exported_policy()`: real safetensors weights + JSON config from `worker.learn.policy.export_policy`.

Both servers authenticate with write-scope tokens of the test's database (`make_token("write")`).
"""

from __future__ import annotations

import asyncio
import socket
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tests.utils.processes import dexlab_process, stop_process, wait_for


@dataclass
class RobotEndpoint:
    """Where a test robot listens."""

    url: str
    port: int


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _listening(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return True
    except OSError:
        return False


@contextmanager
def sim_robot(task: str = "bottle") -> Iterator[RobotEndpoint]:
    """Serve the real robot endpoint in a thread of this process for the duration of the block."""
    from worker.robot.server import serve_robot

    port = free_port()
    loop = asyncio.new_event_loop()
    stop = asyncio.Event()
    failure: list[BaseException] = []

    def main() -> None:
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(serve_robot("127.0.0.1", port, task, stop))
        except BaseException as exc:  # noqa: BLE001 - reported to the test below
            failure.append(exc)
        finally:
            loop.close()

    thread = threading.Thread(target=main, name=f"robot-{port}", daemon=True)
    thread.start()
    wait_for(lambda: bool(failure) or _listening(port), timeout=30, what="the robot endpoint")
    if failure:
        raise RuntimeError(f"robot endpoint did not start: {failure[0]!r}")
    try:
        yield RobotEndpoint(url=f"ws://127.0.0.1:{port}/v1/robot", port=port)
    finally:
        loop.call_soon_threadsafe(stop.set)
        thread.join(timeout=10)


@contextmanager
def robot_process(env: dict[str, str], log_dir: Path, task: str = "bottle") -> Iterator[RobotEndpoint]:
    """Run `dexlab robot --task TASK` on a free port for the duration of the block."""
    port = free_port()
    log = log_dir / f"robot-{port}.log"
    proc: subprocess.Popen[bytes] = dexlab_process(["robot", "--task", task, "--host", "127.0.0.1",
                                                    "--port", str(port)], env, log)
    try:
        wait_for(lambda: proc.poll() is not None or _listening(port), timeout=60, what="dexlab robot")
        if proc.poll() is not None:
            raise RuntimeError(f"dexlab robot exited: {log.read_text()[-2000:]}")
        yield RobotEndpoint(url=f"ws://127.0.0.1:{port}/v1/robot", port=port)
    finally:
        stop_process(proc)


def exported_policy(seed: int = 0, hidden: int = 16) -> tuple[bytes, dict[str, Any]]:
    """A small random ReLU MLP exported as the robot expects it (20 -> hidden -> 8, tanh output)."""
    import torch

    from worker.learn.policy import export_policy

    generator = torch.Generator().manual_seed(seed)
    layers = [(torch.randn(hidden, 20, generator=generator) * 0.1, torch.zeros(hidden)),
              (torch.randn(8, hidden, generator=generator) * 0.1, torch.zeros(8))]
    return export_policy(layers, algorithm="bc", output="tanh", extra={"test_seed": seed})
